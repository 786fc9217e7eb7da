"""``crawler train``: train the RL baseline (crawler_env/train.py)."""

from __future__ import annotations

import argparse
import json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from crawler_env.train import __doc__ as doc
    from crawler_env.train import add_arguments

    p = subparsers.add_parser("train", help="train the RL baseline with Stable-Baselines3",
                              description=doc.split("\n\n")[0] + " " + doc.split("\n\n")[1])
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from crawler_env.train import args_from_namespace, train

    print(json.dumps(train(args_from_namespace(args)), indent=2))
    return 0

#!/usr/bin/env python3
"""Train the RL baseline (see crawler_env/rl/train.py; same as ``crawler train``)."""

import sys

from crawler_env.cli import console

if __name__ == "__main__":
    console(["train", *sys.argv[1:]])

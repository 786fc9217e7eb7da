"""The ``crawler`` command: one entry point, one module per subcommand.

Each subcommand module defines ``add_parser(subparsers)`` and sets ``func`` on its parser.
Heavy imports (MuJoCo, matplotlib, torch, rerun) happen inside ``func`` so that
``crawler --help`` stays fast.  Errors in user input surface as ``ValueError`` (or
``FileNotFoundError``/``PermissionError`` for paths) and are printed as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path

# Order is the order shown by ``crawler --help``.
_SUBCOMMANDS: tuple[str, ...] = (
    "corrector_cmd",
    "plan_cmd",
    "plan_maps_cmd",
    "crawl_cmd",
    "goto_cmd",
    "gait_sweep_cmd",
    "regions_cmd",
    "figures_cmd",
    "model_cmd",
    "demo_cmd",
    "record_cmd",
    "playback_cmd",
    "envelope_cmd",
    "train_cmd",
    "tune_cmd",
    "evaluate_cmd",
    "compare_cmd",
    "bench_cmd",
)

USAGE_ERROR = 2
ANGLE_LAW_NAMES = ("linear", "quintic")  # the keys of controllers.angle_laws.ANGLE_LAWS


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see --help)\n")


def add_controller_arguments(p: argparse.ArgumentParser, *, default: str | None = None,
                             required: bool = False) -> None:
    """``--controller NAME`` (from ``controllers.registry``) and ``--model PATH``."""
    from controllers.registry import CONTROLLERS

    lines = "; ".join(f"{name}: {entry.description}" for name, entry in CONTROLLERS.items())
    p.add_argument("--controller", choices=list(CONTROLLERS), default=default,
                   required=required,
                   help=f"{lines}" + (f" (default {default})" if default else ""))
    takes = [name for name, entry in CONTROLLERS.items() if entry.takes_model]
    p.add_argument("--model", type=Path, default=None, metavar="PATH",
                   help=f"{', '.join(takes)} only: a training run folder (model.zip + "
                        "vecnormalize.pkl) or its model .zip (default: the policy shipped "
                        "with the package)")


def add_task_arguments(p: argparse.ArgumentParser, *, settle_help: str) -> None:
    """The flags of one paper maneuver: --phi-star, --dl1, --p, --time, --settle, --law."""
    p.add_argument("--phi-star", type=float, default=30.0, metavar="DEG",
                   help="φ*, the angle between links 1 and 2 at the start, in (0, 180) deg "
                        "(default 30)")
    p.add_argument("--dl1", type=float, default=0.25, metavar="X",
                   help="Δl_1m = Δl_3m as a fraction of l^0, in [0, 0.9] (default 0.25)")
    p.add_argument("--p", type=float, default=1.0,
                   help="p = Δl_1m / Δl_2m, > 0 (eq. 47; default 1)")
    p.add_argument("--time", type=float, default=8.0, metavar="T",
                   help="maneuver time T in simulated seconds, in (0, 3600] (default 8)")
    p.add_argument("--settle", type=float, default=2.0, metavar="S", help=settle_help)
    p.add_argument("--law", choices=ANGLE_LAW_NAMES, default="linear",
                   help="angle law of links 1 and 3 (analytic controller): the paper's linear "
                        "law (eq. 46) or a rest-to-rest quintic (default linear)")


def check_task_times(args: argparse.Namespace) -> None:
    """--time in (0, 3600] and --settle in [0, 3600] simulated seconds."""
    from controllers.validation import check_scalar

    check_scalar("--time", args.time, 0.0, 3600.0, lo_open=True)
    check_scalar("--settle", args.settle, 0.0, 3600.0)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every subcommand registered."""
    parser = OneLineParser(
        prog="crawler",
        description=(
            "Simulator and controllers for the three-link crawling robot with telescopic links "
            "and switchable-friction supports (Vorochaeva & Savin, 2020)."
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=OneLineParser)
    for name in _SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``crawler`` command; return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:  # bad values, missing or unwritable paths
        print(f"crawler {args.command}: error: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        print(f"crawler {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

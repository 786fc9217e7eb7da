"""The ``crawler`` command: one entry point, one module per subcommand.

Each subcommand module defines ``add_parser(subparsers)`` and sets ``func`` on its parser.
Heavy imports (MuJoCo, matplotlib, torch, rerun) happen inside ``func`` so that
``crawler --help`` stays fast.  Errors in user input surface as ``ValueError`` (or
``FileNotFoundError``/``PermissionError`` for paths) and are printed as one line with exit code 2.
Every numeric option is bounded (``crawler_env.common.budget.add_bounded``): its range is in its
help and a value outside it is refused before any work. Ctrl-C prints one line, what was kept and
where, and exits with code 130.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from crawler_env import ENV_ID
from crawler_env.common.budget import add_bounded, check_bounds

# Order is the order shown by ``crawler --help``.
_SUBCOMMANDS: tuple[str, ...] = (
    "corrector_cmd",
    "plan_cmd",
    "plan_maps_cmd",
    "crawl_cmd",
    "goto_cmd",
    "goto_random_cmd",
    "scenes_cmd",
    "passages_cmd",
    "gait_sweep_cmd",
    "optimize_gait_cmd",
    "gait_bound_cmd",
    "compare_gaits_cmd",
    "compare_goals_cmd",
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
    "robustness_cmd",
    "switching_cmd",
    "bench_cmd",
)

USAGE_ERROR = 2
INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it
MAX_SEED = 2**32 - 1  # numpy's and Gymnasium's seeds
ANGLE_LAW_NAMES = ("linear", "quintic", "bang-bang")  # controllers.paper.angle_laws.ANGLE_LAWS


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see --help)\n")


def add_controller_arguments(
    p: argparse.ArgumentParser,
    *,
    default: str | None = None,
    required: bool = False,
    env: str | None = ENV_ID,
) -> None:
    """``--controller NAME`` (from ``crawler_env.control.registry``: those that run on ``env``,
    every one for None) and ``--model PATH``."""
    from crawler_env.control.registry import CONTROLLERS, controller_names

    names = controller_names(env)
    lines = "; ".join(f"{name}: {CONTROLLERS[name].description}" for name in names)
    p.add_argument(
        "--controller",
        choices=names,
        default=default,
        required=required,
        help=f"{lines}" + (f" (default {default})" if default else ""),
    )
    takes = [name for name, entry in CONTROLLERS.items() if entry.takes_model]
    p.add_argument(
        "--model",
        type=Path,
        default=None,
        metavar="PATH",
        help=f"{', '.join(takes)} only: a training run folder (model.zip + "
        "vecnormalize.pkl) or its model .zip (default: the policy shipped "
        "with the package)",
    )


def add_task_arguments(p: argparse.ArgumentParser, *, settle_help: str) -> None:
    """The flags of one paper maneuver: --phi-star, --dl1, --p, --time, --settle, --law."""
    from controllers.paper.experiment import DEMO_TASK
    from crawler_env.envs.reconfigure import MAX_TIME_S
    from crawler_env.runs.maneuver import MANEUVER_TIME_S, SETTLE_TIME_S

    phi_star, dl1, p_ratio = DEMO_TASK
    add_bounded(
        p,
        "--phi-star",
        type=float,
        lo=0.0,
        hi=180.0,
        lo_open=True,
        hi_open=True,
        default=phi_star,
        metavar="DEG",
        help=f"φ*, the angle between links 1 and 2 at the start, deg (default {phi_star:g})",
    )
    add_bounded(
        p,
        "--dl1",
        type=float,
        lo=0.0,
        hi=0.9,
        default=dl1,
        metavar="X",
        help=f"Δl_1m = Δl_3m as a fraction of l^0 (default {dl1:g})",
    )
    add_bounded(
        p,
        "--p",
        type=float,
        lo=0.0,
        hi=P_MAX,
        lo_open=True,
        default=p_ratio,
        help=f"p = Δl_1m / Δl_2m (eq. 47; default {p_ratio:g})",
    )
    add_bounded(
        p,
        "--time",
        type=float,
        lo=0.0,
        hi=MAX_TIME_S,
        lo_open=True,
        default=MANEUVER_TIME_S,
        metavar="T",
        help=f"maneuver time T in simulated seconds (default {MANEUVER_TIME_S:g})",
    )
    add_bounded(
        p,
        "--settle",
        type=float,
        lo=0.0,
        hi=MAX_TIME_S,
        default=SETTLE_TIME_S,
        metavar="S",
        help=settle_help,
    )
    p.add_argument(
        "--law",
        choices=ANGLE_LAW_NAMES,
        default="linear",
        help="angle law of links 1 and 3 (analytic controller): the paper's linear "
        "law (eq. 46) or a rest-to-rest quintic (default linear)",
    )


TASK_TIME_FLAGS = {"maneuver_time_s": ("time", "--time"), "settle_time_s": ("settle", "--settle")}
"""The env arguments of ``add_task_arguments``' time flags, for ``env_flags``."""

P_MAX = 1e6
"""Largest p of the paper's experiment on the command line (``ReconfigurationTask``'s cap)."""
DL1_MAX = 1e3
"""Largest Δl_1m of ``crawler corrector`` and ``crawler model`` (``RobotParams``' cap)."""


def add_seed_argument(p: argparse.ArgumentParser, what: str) -> None:
    """``--seed N`` in [0, 2^32 - 1]."""
    add_bounded(
        p, "--seed", type=int, lo=0, hi=MAX_SEED, default=0, help=f"seed of {what} (default 0)"
    )


def add_robot_argument(p: argparse.ArgumentParser, note: str = "") -> None:
    """``--robot FILE``: a JSON or TOML file of ``RobotParams`` fields (``robot_from_args``)."""
    p.add_argument(
        "--robot",
        type=Path,
        default=None,
        metavar="FILE",
        help="a JSON or TOML file of RobotParams fields (default: the default robot"
        + (f"; {note}" if note else "")
        + ")",
    )


def robot_from_args(args: argparse.Namespace):
    """The ``RobotParams`` of ``--robot`` (None without it)."""
    from crawler_env.model.params import load_robot_file

    return None if args.robot is None else load_robot_file(args.robot)


def version_text() -> str:
    """What ``crawler --version`` prints: the package's version, MuJoCo's, Gymnasium's and
    Python's (the versions a bug report needs)."""
    import platform

    import gymnasium
    import mujoco

    from crawler_env._version import __version__

    return (
        f"crawler {__version__} (telescopic-crawler), MuJoCo {mujoco.__version__}, "
        f"Gymnasium {gymnasium.__version__}, Python {platform.python_version()}"
    )


class _VersionAction(argparse.Action):
    """``--version``: print ``version_text()`` and exit 0 (computed only when asked)."""

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        print(version_text())
        parser.exit(0)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every subcommand registered."""
    parser = OneLineParser(
        prog="crawler",
        description=(
            "Simulator and controllers for the three-link crawling robot with telescopic links "
            "and switchable-friction supports (Vorochaeva & Savin, 2020)."
        ),
    )
    parser.add_argument(
        "--version",
        action=_VersionAction,
        nargs=0,
        default=argparse.SUPPRESS,
        help="print the package's version, MuJoCo's, Gymnasium's and Python's, and exit",
    )
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=OneLineParser
    )
    for name in _SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def given_options(argv: Sequence[str] | None) -> frozenset[str]:
    """The destinations of the options ``argv`` sets itself (not those left at a default)."""
    quiet = build_parser()
    parsers = [quiet]
    while parsers:
        p = parsers.pop()
        p._defaults.clear()  # set_defaults(func=...) of each subcommand
        for action in p._actions:
            action.default = argparse.SUPPRESS
            if isinstance(action, argparse._SubParsersAction):
                parsers.extend(action.choices.values())
    return frozenset(vars(quiet.parse_args(argv)))


def env_flags(
    args: argparse.Namespace, flags: dict[str, tuple[str, str]]
) -> tuple[dict[str, object], dict[str, tuple[object, str]]]:
    """The env arguments that options set, as ``(defaults, fixed)`` for
    ``crawler_env.control.registry.env_arguments``: ``flags`` is ``{argument: (dest, flag)}``;
    an option given on the command line is fixed (a controller's spec may not change it), one
    left at its default is a default (the spec's value replaces it)."""
    defaults: dict[str, object] = {}
    fixed: dict[str, tuple[object, str]] = {}
    for argument, (dest, flag) in flags.items():
        value = getattr(args, dest)
        if dest in getattr(args, "given", ()):
            fixed[argument] = (value, f"{flag} {value:g}" if isinstance(value, float) else flag)
        else:
            defaults[argument] = value
    return defaults, fixed


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``crawler`` command; return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.given = given_options(argv)
    try:
        check_bounds(args)
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:  # bad values, missing or unwritable paths
        print(f"crawler {args.command}: error: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt as exc:  # its text, if any, says what was kept and where
        note = f"; {exc}" if str(exc) else ""
        print(f"crawler {args.command}: interrupted{note}", file=sys.stderr)
        return INTERRUPTED


def exit_with(code: int) -> NoReturn:
    """End the process with ``code``. After Ctrl-C the files are closed and the workers
    stopped, so the interpreter's teardown (0.6 s with torch loaded) is skipped."""
    if code == INTERRUPTED:
        # multiprocessing's own exit handler first: it releases the semaphores of a stopped
        # process pool (else the resource tracker warns of leaked ones after we are gone)
        if "multiprocessing.util" in sys.modules:
            sys.modules["multiprocessing.util"]._exit_function()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


def console(argv: Sequence[str] | None = None) -> NoReturn:
    """The ``crawler`` executable: ``main`` and ``exit_with`` its code."""
    exit_with(main(argv))


if __name__ == "__main__":  # pragma: no cover
    console()

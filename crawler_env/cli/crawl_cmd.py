"""``crawler crawl``: one gait of the gait block in closed-loop physics."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

MAX_CYCLES = 1000
"""Most cycles of one run (a cycle is 2 stages of at most a few seconds)."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from controllers.gait.catalogue import (
        GAITS,
        SETTLE_RANGE_S,
        SETTLE_S,
        STAGE_TIME_RANGE_S,
        STAGE_TIME_S,
    )
    from crawler_env.cli import add_robot_argument
    from crawler_env.cli.switching_cmd import add_switching_arguments
    from crawler_env.common.budget import add_bounded

    gaits = [name for name, entry in GAITS.items() if not entry.seeks_goal]
    p = subparsers.add_parser(
        "crawl",
        help="run a gait (inchworm, turn, shift) in physics and measure it",
        description=(
            "Run one gait of the gait block on CrawlerLocomotion-v0 in closed-loop physics: "
            "each stage fixes some supports (f_max) and frees the others (f_min), the "
            "reference-input block plans it from the measured state with the anchored pair "
            "of supports, the link control block tracks it (eq. 41). Prints displacement per "
            "cycle in body lengths (BL = Σ l_i^0), speed, heading change, the slip of the "
            "fixed supports in every stage, energy and cost of transport, and the "
            "quasi-static prediction; writes a PNG of the supports' paths and a Rerun "
            f"recording. Gaits: {', '.join(gaits)}. Exit code 0 when every stage ran, 1 "
            "when the gait stopped at a stage the message module calls impossible (the "
            "reason on stderr), 2 for bad options."
        ),
    )
    p.add_argument("--gait", choices=gaits, default=None, help="the gait to run")
    p.add_argument(
        "--gait-file",
        type=Path,
        default=None,
        metavar="FILE",
        help="run the gait of a gait file (crawler optimize-gait writes them; "
        "models/gaits/ holds the shipped ones) instead of --gait",
    )
    add_robot_argument(p, "with --gait-file: the file's robot, which --robot must equal")
    p.add_argument("--list", action="store_true", help="name the gaits and exit")
    p.add_argument(
        "--controller",
        choices=("gait", "c-gait", "c-gait-float"),
        default="gait",
        help="the gait block that runs it: gait (Python, the default), c-gait or "
        "c-gait-float (the C library of controllers/c through ctypes, double or float)",
    )
    add_bounded(
        p,
        "--cycles",
        type=int,
        lo=1,
        hi=MAX_CYCLES,
        default=4,
        metavar="N",
        help="cycles (2 stages each), in {range} (default 4)",
    )
    add_bounded(
        p,
        "--stage-time",
        type=float,
        lo=STAGE_TIME_RANGE_S[0],
        hi=STAGE_TIME_RANGE_S[1],
        default=STAGE_TIME_S,
        metavar="S",
        help=f"duration T of each stage's motion [s], in {{range}} (default "
        f"{STAGE_TIME_S:g}; turns take at least |Δψ| / 0.3 rad/s)",
    )
    add_bounded(
        p,
        "--settle",
        type=float,
        lo=SETTLE_RANGE_S[0],
        hi=SETTLE_RANGE_S[1],
        default=SETTLE_S,
        metavar="S",
        help="time held at each stage's target before the pads switch [s], in "
        f"{{range}} (default {SETTLE_S:g})",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/crawl"),
        metavar="DIR",
        help="folder for <gait>.png, <gait>.json and <gait>.rrd (default out/crawl)",
    )
    p.add_argument("--no-record", action="store_true", help="do not write the .rrd file")
    add_switching_arguments(p)
    p.add_argument(
        "--gif",
        action="store_true",
        help="also write an animated GIF (a camera tracking the chain, 2x real "
        "time; needs MUJOCO_GL=egl or osmesa without a display)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: gait, cycles, displacement_m, "
        "body_lengths_per_cycle, speed_body_lengths_per_s, "
        "heading_change_deg_per_cycle, predicted_body_lengths_per_cycle, "
        "max_slip_fixed_rel, energy_j, cost_of_transport, stages, wall_time_s",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from controllers.gait.catalogue import GAITS, SETTLE_S, STAGE_TIME_S
    from crawler_env.cli import robot_from_args
    from crawler_env.cli.switching_cmd import switching_params
    from crawler_env.common.io import atomic_open
    from crawler_env.runs.crawl import plot_paths, run_gait
    from crawler_env.runs.gait_file import read_gait_file, run_gait_file
    from crawler_env.viz.video import FrameGrabber, check_rendering

    if args.list:
        for name, entry in GAITS.items():
            if not entry.seeks_goal:  # `crawler goto` runs those
                print(name)
        return 0
    if args.gait is None and args.gait_file is None:
        raise ValueError(
            "--gait NAME is required, or --gait-file FILE (crawler crawl --list names the gaits)"
        )
    if args.gait is not None and args.gait_file is not None:
        raise ValueError("give --gait NAME or --gait-file FILE, not both")
    robot = robot_from_args(args)
    params = switching_params(args, base=robot)  # a bad switching model fails before any work
    gait_file = None
    if args.gait_file is not None:  # every check of the file before any work
        if args.controller != "gait":
            raise ValueError("--gait-file runs on the Python gait block: --controller gait")
        if args.stage_time != STAGE_TIME_S or args.settle != SETTLE_S:
            raise ValueError(
                "--stage-time and --settle do not go with --gait-file: its phases set them"
            )
        gait_file = read_gait_file(args.gait_file)
        gait_file.check_robot(params or gait_file.robot)
    label = args.gait if gait_file is None else gait_file.name
    env_kwargs = None if params is None else {"robot_params": params}
    if args.gif:
        check_rendering()
    args.out.mkdir(parents=True, exist_ok=True)
    record = None if args.no_record else _record_path(args.out / f"{label}.rrd")
    with FrameGrabber() if args.gif else contextlib.nullcontext() as grab:
        if gait_file is not None:
            result = run_gait_file(
                gait_file, cycles=args.cycles, robot=params, record=record, on_step=grab
            )
        else:
            result = run_gait(
                args.gait,
                cycles=args.cycles,
                stage_time_s=args.stage_time,
                settle_s=args.settle,
                record=record,
                on_step=grab,
                gait_block=args.controller,
                env_kwargs=env_kwargs,
            )
        summary = result.summary()
        summary["outputs"] = {"plot": str(plot_paths(result, args.out / f"{label}.png"))}
        if grab is not None:
            summary["outputs"]["gif"] = str(grab.save(args.out / f"{label}.gif"))
    if record is not None:
        summary["outputs"]["recording"] = str(record)
    with atomic_open(args.out / f"{label}.json") as fh:
        json.dump(summary, fh, indent=2)
    if args.json:
        print(json.dumps(summary))
    else:
        print_summary(summary)
    if result.stopped is not None:  # as `crawler plan` does for "no plan"
        print(f"crawler crawl: the {label} gait stopped at {result.stopped}", file=sys.stderr)
        return 1
    return 0


def _record_path(path: Path) -> Path | None:
    """``path`` if rerun-sdk is installed, else None (with a note)."""
    import sys

    try:
        import crawler_env.viz.recording  # noqa: F401
    except ImportError as exc:
        print(f"crawler: no recording ({exc}; --no-record silences this)", file=sys.stderr)
        return None
    return path


def print_summary(s: dict) -> None:
    """The text report of a gait's run."""
    predicted = s.get("predicted_body_lengths_per_cycle")
    print(
        f"crawler {s['gait']}: {s['displacement_m']:.4f} m in {s['sim_time_s']:.2f} s "
        f"simulated ({s['wall_time_s']:.2f} s wall)"
    )
    print(
        f"  per cycle        : {s['body_lengths_per_cycle']:.4f} BL"
        + ("" if predicted is None else f" (quasi-static prediction {predicted:.4f} BL)")
        + f", {s['heading_change_deg_per_cycle']:.2f}° heading"
    )
    print(f"  speed            : {s['speed_body_lengths_per_s']:.4f} BL/s")
    print(f"  max slip, fixed  : {100 * s['max_slip_fixed_rel']:.3f} % of l0")
    cot = s["cost_of_transport"]
    print(
        f"  energy           : {s['energy_j']:.3f} J, cost of transport "
        f"{'-' if cot is None else f'{cot:.4f}'}"
    )
    for k, st in enumerate(s["stages"]):
        fixed = "".join("F" if f else "." for f in st["fixed"])
        note = f"  {st['message']}" if st["impossible"] else ""
        print(
            f"  stage {k:3d} {fixed} {st['name']:<40s} {st['duration_s']:5.2f} s  slip "
            f"{100 * st['max_slip_fixed_rel']:.3f} %  friction use "
            f"{100 * st['friction_use']:.0f} %{note}"
        )
    for name, path in s.get("outputs", {}).items():
        print(f"  {name:16s} : {path}")

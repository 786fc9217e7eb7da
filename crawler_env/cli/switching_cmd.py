"""``crawler switching``: what pads that take time to switch cost each controller.

Also ``add_switching_arguments`` and ``switching_params``: the flags of a robot's switching
model (a preset, engagement and release times, the ramp's share, the residual friction) that
``crawler crawl`` takes too.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_switching_arguments(p: argparse.ArgumentParser) -> None:
    """``--switching PRESET``, ``--switch-engage-ms``, ``--switch-release-ms``,
    ``--switch-ramp-share`` and ``--switch-residual``: the pads' switching model."""
    from crawler_env.common.budget import add_bounded
    from crawler_env.model.params import MAX_SWITCH_S, SWITCHING_PRESETS

    p.add_argument(
        "--switching",
        choices=list(SWITCHING_PRESETS),
        default=None,
        help="the pads' switching model of an actuator class (models/README.md; default "
        "instant, eq. 2); the --switch-* flags change it",
    )
    for flag, what in (("--switch-engage-ms", "engage"), ("--switch-release-ms", "release")):
        add_bounded(
            p,
            flag,
            type=float,
            lo=0.0,
            hi=1000.0 * MAX_SWITCH_S,
            default=None,
            metavar="MS",
            help=f"time every support's pads take to {what} [ms], in {{range}}",
        )
    add_bounded(
        p,
        "--switch-ramp-share",
        type=float,
        lo=0.0,
        hi=1.0,
        default=None,
        metavar="R",
        help="share of each switch time over which the friction ramps, the rest a dead "
        "time, in {range} (default 1: a ramp)",
    )
    add_bounded(
        p,
        "--switch-residual",
        type=float,
        lo=0.0,
        hi=10.0,
        default=None,
        metavar="F",
        help="friction a released pad keeps, between the robot's f_min and f_max (checked "
        "against them), in {range} (default f_min)",
    )


def switching_params(args: argparse.Namespace, base=None):
    """The ``RobotParams`` of the switching flags on ``base`` (the default robot when None),
    or ``base`` when none is given (None: the default robot, instant)."""
    from crawler_env.model.params import RobotParams

    changes = {
        name: value
        for name, value in (
            ("switch_engage_s", args.switch_engage_ms),
            ("switch_release_s", args.switch_release_ms),
        )
        if value is not None
    }
    changes = {k: v / 1000.0 for k, v in changes.items()}
    if args.switch_ramp_share is not None:
        changes["switch_ramp_share"] = args.switch_ramp_share
    if args.switch_residual is not None:
        changes["switch_residual_friction"] = args.switch_residual
    if args.switching is None and not changes:
        return base
    robot = base or RobotParams()
    params = robot if args.switching is None else robot.with_switching(args.switching)
    return params.replace(**changes) if changes else params


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from crawler_env.common.budget import CORES, add_bounded
    from crawler_env.model.params import SWITCHING_PRESETS
    from crawler_env.runs.batch import add_backend_arguments
    from crawler_env.sweeps.switching import (
        DEFAULT_CYCLES,
        DEFAULT_GOALS,
        DEFAULT_PER_REGION,
        MANEUVER_CONTROLLERS,
        MAX_GOALS,
        MAX_PER_REGION,
        PRESETS,
        SWITCH_TIMES_MS,
    )

    p = subparsers.add_parser(
        "switching",
        help="what slow pads cost: the paper maneuver, the crawl, goto and the learned "
        "gait against the pads' switching time",
        description="Run the paper maneuver (analytic, observer, planner, RL; starting as a "
        "gait's stage, its pads switching), the gait block's straight crawl and goto, and "
        "the learned forward gait with pads that take time to switch: engagement = release "
        "time T for each --times-ms, and the actuator presets. Each runs as is (the "
        "controllers' model has the instant switch) and re-tuned (their model has the "
        "switching times, which the gait block and the analytic controllers wait for); "
        "--forward-model and --maneuver-model add policies trained on slow pads. Writes "
        "switching.md, switching.json and switching.png to --out.",
    )
    p.add_argument(
        "--times-ms",
        default=",".join(f"{t:g}" for t in SWITCH_TIMES_MS),
        metavar="T1,T2,...",
        help="switching times [ms], each in [0, 10000] (default "
        f"{','.join(f'{t:g}' for t in SWITCH_TIMES_MS)})",
    )
    p.add_argument(
        "--presets",
        default=",".join(PRESETS),
        metavar="NAMES",
        help=f"actuator presets to add, of {', '.join(SWITCHING_PRESETS)} (default "
        f"{','.join(PRESETS)}; '' for none)",
    )
    add_bounded(
        p,
        "--ramp-share",
        type=float,
        lo=0.0,
        hi=1.0,
        default=1.0,
        metavar="R",
        help="share of each time over which the friction ramps (the rest a dead time) "
        "for the --times-ms cases, in {range} (default 1)",
    )
    p.add_argument(
        "--controllers",
        default=",".join(MANEUVER_CONTROLLERS),
        help=f"the paper maneuver's controllers (default {','.join(MANEUVER_CONTROLLERS)})",
    )
    add_bounded(
        p,
        "--tasks-per-region",
        type=int,
        lo=0,
        hi=MAX_PER_REGION,
        default=DEFAULT_PER_REGION,
        metavar="N",
        help=f"held-out maneuver tasks per region 2, 1, 3, in {{range}} (default "
        f"{DEFAULT_PER_REGION}; 0 skips the maneuver)",
    )
    add_bounded(
        p,
        "--goals",
        type=int,
        lo=0,
        hi=MAX_GOALS,
        default=DEFAULT_GOALS,
        metavar="N",
        help=f"goto's seeded goals, in {{range}} (default {DEFAULT_GOALS}; 0 skips goto)",
    )
    add_bounded(
        p,
        "--cycles",
        type=int,
        lo=1,
        hi=100,
        default=DEFAULT_CYCLES,
        metavar="N",
        help=f"cycles of the straight crawl, in {{range}} (default {DEFAULT_CYCLES})",
    )
    p.add_argument(
        "--forward-model",
        type=Path,
        default=None,
        metavar="PATH",
        help="a forward policy trained on slow pads (a run folder or its model .zip): "
        "the learned gait's retrained variant",
    )
    p.add_argument(
        "--maneuver-model",
        type=Path,
        default=None,
        metavar="PATH",
        help="a maneuver policy trained on slow pads (crawler train --randomize switching "
        "--switch-from free,fixed,fixed,free; a run folder or its model .zip): the rl "
        "controller's retrained variant",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="0 and 30 ms, no preset, one task per region, one goal (a smoke test)",
    )
    p.add_argument("--out", type=Path, default=Path("out/switching"), help="output folder")
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="PNG",
        help="the plot (default OUT/switching.png)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_backend_arguments(p, default_workers=min(2, CORES))
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from controllers.validation import format_duration
    from crawler_env.common.budget import announce, comma_floats
    from crawler_env.control.registry import CONTROLLERS, load_controller
    from crawler_env.model.params import MAX_SWITCH_S, SWITCHING_PRESETS
    from crawler_env.runs.batch import backend_from_args
    from crawler_env.sweeps.switching import cases, jobs, markdown, run_sweep, write_outputs

    times = comma_floats("--times-ms", args.times_ms, 0.0, 1000.0 * MAX_SWITCH_S)
    presets = [n.strip() for n in args.presets.split(",") if n.strip()]
    for name in presets:
        if name not in SWITCHING_PRESETS:
            raise ValueError(f"--presets: {name!r} is not one of {list(SWITCHING_PRESETS)}")
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    for name in controllers:
        if name not in CONTROLLERS or "CrawlerReconfigure-v1" not in CONTROLLERS[name].envs:
            raise ValueError(f"--controllers: {name!r} does not run the paper maneuver")
        load_controller(name)  # a missing policy fails before any work
    per_region, goals = args.tasks_per_region, args.goals
    if args.quick:
        times, presets, per_region, goals = (0.0, 30.0), [], 1, 1
    switch_cases = cases(times, presets, args.ramp_share)
    forward = None if args.forward_model is None else str(args.forward_model)
    if forward is not None:
        load_controller("rl", forward, env="CrawlerLocomotion-v0")
    maneuver = None if args.maneuver_model is None else str(args.maneuver_model)
    if maneuver is not None:
        load_controller("rl", maneuver, env="CrawlerReconfigure-v1")
    backend = backend_from_args(args)
    items = jobs(
        switch_cases,
        controllers=controllers,
        n_per_region=per_region,
        n_goals=goals,
        cycles=args.cycles,
        forward_model=forward,
        maneuver_model=maneuver,
    )
    seconds = {"maneuver": 0.3, "crawl": 1.0, "goal": 3.0, "forward": 5.0}
    estimate = sum(seconds[j.row] for j in items) / backend.workers
    announce(
        "crawler switching",
        f"{len(switch_cases)} cases, {len(items)} episodes {backend.describe()}: about "
        f"{format_duration(estimate)}",
    )
    summary = run_sweep(
        switch_cases,
        controllers=controllers,
        n_per_region=per_region,
        n_goals=goals,
        cycles=args.cycles,
        forward_model=forward,
        maneuver_model=maneuver,
        backend=backend,
        progress=False if args.json else "switching",
    )
    paths = write_outputs(summary, args.out, args.plot)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(markdown(summary).rstrip())
    print(
        f"\nwrote {paths['md']}, {paths['json']}, {paths['png']} ({summary['wall_time_s']:.0f} s)"
    )
    return 0

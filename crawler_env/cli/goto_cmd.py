"""``crawler goto``: the goal-seeking gait block, from the start to a goal pose."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from controllers.gaits import STAGE_TIME_RANGE_S
    from crawler_env.budget import add_bounded

    p = subparsers.add_parser(
        "goto", help="crawl to a goal pose (x, y, heading) on the plane",
        description=(
            "Plan stages from the start (the straight chain along +x, its midpoint at the "
            "origin) to the goal pose and run them in closed-loop physics on CrawlerGoal-v0, "
            "re-deciding from the measured pose after every stage: turn towards the goal, "
            "crawl (inchworm), turn to the goal's heading, step onto it. A stage the corrector "
            "declares impossible goes back to the gait block, which offers a smaller one. The "
            "pose is the midpoint of O1 and O4 and the direction from O1 to O4. Reached: "
            "within 1 % of BL and 1°. Exit code 0 when reached, 1 when not."))
    add_bounded(p, "--x", type=float, lo=-10.0, hi=10.0, required=True, metavar="M",
                help="goal x [m], in {range}")
    add_bounded(p, "--y", type=float, lo=-10.0, hi=10.0, required=True, metavar="M",
                help="goal y [m], in {range}")
    add_bounded(p, "--heading", type=float, lo=-360.0, hi=360.0, default=0.0, metavar="DEG",
                help="goal heading [deg], in {range} (default 0); the goal must lie "
                        "within 3 BL (1.8 m) of the start, and one the robot cannot reach "
                        "within --max-time (whole strokes, turns at 0.3 rad/s) is refused "
                        "before the run")
    add_bounded(p, "--max-time", type=float, lo=0.0, hi=3600.0, lo_open=True, default=180.0,
                metavar="S", help="simulated time allowed [s], in {range} (default 180)")
    add_bounded(p, "--stage-time", type=float, lo=STAGE_TIME_RANGE_S[0],
                hi=STAGE_TIME_RANGE_S[1], default=1.3, metavar="S",
                help="duration of an inchworm stage [s], in {range} (default 1.3)")
    p.add_argument("--out", type=Path, default=Path("out/goto"), metavar="DIR",
                   help="folder for goto.png, goto.json, goto.rrd (default out/goto)")
    p.add_argument("--no-record", action="store_true", help="do not write the .rrd file")
    p.add_argument("--gif", action="store_true",
                   help="also write an animated GIF (a camera tracking the chain, 4x real "
                        "time; needs MUJOCO_GL=egl or osmesa without a display)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: reached, final_pose, position_error_m, "
                        "heading_error_deg, stages_run, replans, sim_time_s, wall_time_s")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from crawler_env.cli.crawl_cmd import _record_path
    from crawler_env.crawl import goto_summary, plot_paths, run_gait
    from crawler_env.io import atomic_open
    from crawler_env.video import FrameGrabber

    goal = (args.x, args.y, args.heading)
    check_goal_in_time(goal, args.max_time, args.stage_time)
    args.out.mkdir(parents=True, exist_ok=True)
    record = None if args.no_record else _record_path(args.out / "goto.rrd")
    grab = FrameGrabber(speedup=4.0) if args.gif else None
    try:
        result = run_gait("goto", stage_time_s=args.stage_time, settle_s=0.2, goal=goal,
                          max_time_s=args.max_time, record=record, on_step=grab)
        summary = goto_summary(result)
        summary["outputs"] = {"plot": str(plot_paths(result, args.out / "goto.png"))}
        if grab is not None:
            summary["outputs"]["gif"] = str(grab.save(args.out / "goto.gif"))
    finally:
        if grab is not None:
            grab.close()
    if record is not None:
        summary["outputs"]["recording"] = str(record)
    with atomic_open(args.out / "goto.json") as fh:
        json.dump(summary, fh, indent=2)
    if args.json:
        print(json.dumps(summary))
    else:
        x, y, h = summary["final_pose"]
        print(f"crawler goto: {'REACHED' if summary['reached'] else 'NOT REACHED'} "
              f"({x:.4f}, {y:.4f}, {h:.2f}°) in {summary['sim_time_s']:.1f} s simulated, "
              f"{summary['stages_run']} stages, {summary['replans']} replans")
        print(f"  errors: {1e3 * summary['position_error_m']:.2f} mm, "
              f"{summary['heading_error_deg']:.2f}°")
        for name, path in summary["outputs"].items():
            print(f"  {name:10s}: {path}")
    return 0 if summary["reached"] else 1


def check_goal_in_time(goal: tuple[float, float, float], max_time_s: float,
                       stage_time_s: float) -> None:
    """ValueError when even whole strokes and the fastest turns need more than
    ``max_time_s`` to reach ``goal`` from the start pose (the origin, heading 0)."""
    import math

    from controllers.gaits import Goto
    from crawler_env.crawl import gait_settings
    from crawler_env.envs.locomotion import check_goal
    from crawler_env.params import RobotParams

    def wrap(a: float) -> float:
        return (a + math.pi) % (2.0 * math.pi) - math.pi

    params = RobotParams()
    settings = gait_settings(params, stage_time_s, 0.2)
    x, y, heading_deg = goal
    check_goal(goal, float(sum(params.l0_m)))
    distance, heading = math.hypot(x, y), math.radians(heading_deg)
    bearing = math.atan2(y, x) if distance > Goto.approach_m else heading
    turn = abs(wrap(bearing)) + abs(wrap(heading - bearing))
    least = Goto.least_time_s(settings, distance, turn)
    if least > max_time_s:
        raise ValueError(f"goal ({x:g}, {y:g}, {heading_deg:g}°) needs at least {least:.0f} s "
                         f"of simulated time; --max-time is {max_time_s:g} s")

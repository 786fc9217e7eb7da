"""``crawler goto``: the goal-seeking gait block, from the start to a goal pose, on the
open plane or through a scene with walls (``--scene``)."""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from controllers.gait.catalogue import STAGE_TIME_RANGE_S, STAGE_TIME_S
    from crawler_env.common.budget import add_bounded
    from crawler_env.model.scenes import MAX_SEED, SCENES
    from crawler_env.runs.crawl import GOTO_GAITS
    from crawler_env.runs.passages import CLEARANCE_RANGE_M, DEFAULT_CLEARANCE_M

    p = subparsers.add_parser(
        "goto",
        help="crawl to a goal pose (x, y, heading), on the plane or through a scene",
        description=(
            "Plan from the start (the straight chain along +x, its midpoint at the origin) to "
            "the goal pose and run the stages in closed-loop physics on CrawlerGoal-v0, "
            "re-deciding from the measured pose after every primitive. The default gait, "
            "goto-planned, runs the first primitive of the least-time plan: an A* search over "
            "crawls forward and backward, turns and sideways shifts on a pose lattice, each "
            "costing the time the gait block plans for it, ended by the fine approach. --gait "
            "goto keeps the rules (turn towards the goal or away from it, crawl head or tail "
            "first, turn to the goal's heading, step onto it), the ones the C library's gait "
            "block runs. A stage the corrector declares impossible goes back to the gait "
            "block, which offers a smaller one. The "
            "pose is the midpoint of O1 and O4 and the direction from O1 to O4. Reached: "
            "within 1 % of BL and 1°. With --scene the gait block reads the scene's walls "
            "and plans every stage clear of them (the passage planner: inchworm on straight "
            "stretches, the chain folded round corners with the rotary drives and shortened "
            "with the telescopic links where the passage is tight); without a goal the "
            "scene's own (the far end of its passage). A width narrower than the narrowest "
            "this robot could pass is refused before motion. Exit code 0 when reached, 1 when "
            f"not (or refused, with the reason). Scenes: {', '.join(SCENES)} (crawler scenes)."
        ),
    )
    p.add_argument(
        "--gait",
        choices=GOTO_GAITS,
        default=GOTO_GAITS[0],
        help="the goal-seeking gait on the open plane: goto-planned (the least-time "
        "planner), goto (the rules) or goto-forward (the rules, never crawling backward); "
        f"default {GOTO_GAITS[0]}",
    )
    p.add_argument(
        "--scene",
        default=None,
        metavar="NAME",
        help="a scene with walls: one of crawler scenes, or an MJCF file that "
        "includes the robot and names its walls wall_* (default: the open "
        "plane)",
    )
    add_bounded(
        p,
        "--width",
        type=float,
        lo=0.0,
        hi=1.0,
        lo_open=True,
        default=None,
        metavar="M",
        help="width of the scene's passage [m], in {range} (default: "
        "the scene's; each scene has its own largest width)",
    )
    seeded = [name for name, scene in SCENES.items() if scene.seeded]
    add_bounded(
        p,
        "--seed",
        type=int,
        lo=0,
        hi=MAX_SEED,
        default=0,
        help=f"layout of the seeded scenes ({', '.join(seeded)}), in {{range}} (default 0)",
    )
    add_bounded(
        p,
        "--clearance",
        type=float,
        lo=CLEARANCE_RANGE_M[0],
        hi=CLEARANCE_RANGE_M[1],
        default=DEFAULT_CLEARANCE_M,
        metavar="M",
        help="room every link keeps from every wall in every planned stage [m], in "
        f"{{range}} (default {DEFAULT_CLEARANCE_M:g})",
    )
    add_bounded(
        p,
        "--x",
        type=float,
        lo=-10.0,
        hi=10.0,
        default=None,
        metavar="M",
        help="goal x [m], in {range} (required without --scene)",
    )
    add_bounded(
        p,
        "--y",
        type=float,
        lo=-10.0,
        hi=10.0,
        default=None,
        metavar="M",
        help="goal y [m], in {range} (required without --scene)",
    )
    add_bounded(
        p,
        "--heading",
        type=float,
        lo=-360.0,
        hi=360.0,
        default=0.0,
        metavar="DEG",
        help="goal heading [deg], in {range} (default 0); the goal must lie "
        "within 3 BL (1.8 m) of the start, and one the robot cannot reach "
        "within --max-time (whole strokes, turns at 0.3 rad/s) is refused "
        "before the run",
    )
    add_bounded(
        p,
        "--max-time",
        type=float,
        lo=0.0,
        hi=3600.0,
        lo_open=True,
        default=None,
        metavar="S",
        help="simulated time allowed [s], in {range} (default 180; 300 with --scene)",
    )
    add_bounded(
        p,
        "--stage-time",
        type=float,
        lo=STAGE_TIME_RANGE_S[0],
        hi=STAGE_TIME_RANGE_S[1],
        default=STAGE_TIME_S,
        metavar="S",
        help=f"duration of an inchworm stage [s], in {{range}} (default {STAGE_TIME_S:g})",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/goto"),
        metavar="DIR",
        help="folder for goto.png, goto.json, goto.rrd (default out/goto)",
    )
    p.add_argument("--no-record", action="store_true", help="do not write the .rrd file")
    p.add_argument(
        "--gif",
        action="store_true",
        help="also write an animated GIF (a camera tracking the chain, 4x real "
        "time; needs MUJOCO_GL=egl or osmesa without a display)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: reached, final_pose, position_error_m, "
        "heading_error_deg, stages_run, replans, sim_time_s, wall_time_s; "
        "with --scene also collisions (count, max_penetration_m, "
        "contact_time_s, max_force_n), min_clearance_m, path_length_m, the "
        "scene, width_m, bound_m, reason, planning_ms and the stages",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.scene is not None:
        return _run_scene(args)
    if args.width is not None:
        raise ValueError("--width sets the width of a scene's passage: give --scene NAME")
    if args.x is None or args.y is None:
        raise ValueError("--x and --y are required without --scene")
    from crawler_env.cli.crawl_cmd import _record_path
    from crawler_env.runs.crawl import goto_summary, plot_paths, run_gait
    from crawler_env.viz.video import FrameGrabber, check_rendering

    max_time = 180.0 if args.max_time is None else args.max_time
    goal = (args.x, args.y, args.heading)
    check_goal_in_time(goal, max_time, args.stage_time, args.gait)
    if args.gif:
        check_rendering()
    args.out.mkdir(parents=True, exist_ok=True)
    record = None if args.no_record else _record_path(args.out / "goto.rrd")
    with FrameGrabber(speedup=4.0) if args.gif else contextlib.nullcontext() as grab:
        result = run_gait(
            args.gait,
            stage_time_s=args.stage_time,
            goal=goal,
            max_time_s=max_time,
            record=record,
            on_step=grab,
        )
        summary = goto_summary(result)
        summary["outputs"] = {"plot": str(plot_paths(result, args.out / "goto.png"))}
        if grab is not None:
            summary["outputs"]["gif"] = str(grab.save(args.out / "goto.gif"))
    return _report(args, summary, record)


def _run_scene(args: argparse.Namespace) -> int:
    """``crawler goto --scene``: the passage planner in physics."""
    from crawler_env.cli.crawl_cmd import _record_path
    from crawler_env.runs import passages
    from crawler_env.runs.crawl import plot_paths
    from crawler_env.viz.video import FrameGrabber, check_rendering

    given = (args.x, args.y)
    if (given[0] is None) != (given[1] is None):
        raise ValueError("give both --x and --y (or neither: the scene's own goal)")
    goal = None if given[0] is None else (args.x, args.y, args.heading)
    task = passages.prepare(
        args.scene, width_m=args.width, seed=args.seed, goal=goal, clearance_m=args.clearance
    )
    max_time = passages.DEFAULT_MAX_TIME_S if args.max_time is None else args.max_time
    if args.gif:
        check_rendering()
    args.out.mkdir(parents=True, exist_ok=True)
    moving = not task.refusal
    record = _record_path(args.out / "goto.rrd") if moving and not args.no_record else None
    frames = FrameGrabber(speedup=4.0) if args.gif and moving else contextlib.nullcontext()
    with frames as grab:
        result = passages.run(
            task, stage_time_s=args.stage_time, max_time_s=max_time, record=record, on_step=grab
        )
        summary = passages.summary(result)
        summary["outputs"] = {}
        if result.crawl is not None:
            title = (
                f"{task.name} {task.width_m:g} m: "
                f"{'reached' if result.reached else 'not reached'} in "
                f"{summary['sim_time_s']:.1f} s, {summary['stages_run']} stages, "
                f"{summary['collisions']['count']} wall contacts, clearance >= "
                f"{1e3 * summary['min_clearance_m']:.1f} mm"
            )
            assert task.map is not None  # a task that moved was mapped first
            summary["outputs"]["plot"] = str(
                plot_paths(
                    result.crawl,
                    args.out / "goto.png",
                    walls=list(task.walls.corners()),
                    route=task.map.route_m,
                    title=title,
                )
            )
        if grab is not None:
            summary["outputs"]["gif"] = str(grab.save(args.out / "goto.gif"))
    return _report(args, summary, record)


def _report(args: argparse.Namespace, summary: dict, record: Path | None) -> int:
    """Write ``goto.json``, print the summary (or its JSON); exit code 0 when reached, else 1."""
    from crawler_env.common.io import atomic_open

    if record is not None:
        summary["outputs"]["recording"] = str(record)
    with atomic_open(args.out / "goto.json") as fh:
        json.dump(summary, fh, indent=2)
    if args.json:
        print(json.dumps(summary))
    else:
        _print(summary)
    return 0 if summary["reached"] else 1


def _print(summary: dict) -> None:
    x, y, h = summary["final_pose"]
    scene = f" through {summary['scene']} ({summary['width_m']:g} m)" if "scene" in summary else ""
    print(
        f"crawler goto{scene}: {'REACHED' if summary['reached'] else 'NOT REACHED'} "
        f"({x:.4f}, {y:.4f}, {h:.2f}°) in {summary['sim_time_s']:.1f} s simulated, "
        f"{summary['stages_run']} stages, {summary['replans']} replans"
    )
    print(
        f"  errors: {1e3 * summary['position_error_m']:.2f} mm, {summary['heading_error_deg']:.2f}°"
    )
    if "collisions" in summary:
        c = summary["collisions"]
        clear = summary["min_clearance_m"]
        print(
            f"  walls: {c['count']} contacts ({c['contact_time_s']:.3f} s, max penetration "
            f"{1e3 * c['max_penetration_m']:.2f} mm, max force {c['max_force_n']:.2f} N), "
            "min clearance "
            + ("-" if clear is None else f"{1e3 * clear:.1f} mm")
            + f", path {summary['path_length_m']:.3f} m"
        )
        if summary.get("planning_ms"):
            pm = summary["planning_ms"]
            print(
                f"  planning per stage: median {pm['median']:.1f} ms, p95 {pm['p95']:.1f} "
                f"ms, max {pm['max']:.1f} ms (map {summary['map_time_s']:.2f} s)"
            )
        if summary.get("reason"):
            print(f"  reason: {summary['reason']}")
    for name, path in summary["outputs"].items():
        print(f"  {name:10s}: {path}")


def check_goal_in_time(
    goal: tuple[float, float, float],
    max_time_s: float,
    stage_time_s: float,
    gait: str = "goto",
) -> None:
    """ValueError when even whole strokes and the fastest turns need more than
    ``max_time_s`` to reach ``goal`` from the start pose (the origin, heading 0), by the
    ``least_time_s`` of ``gait``."""
    import math
    from typing import Any

    from controllers.gait.catalogue import GAITS, Goto
    from crawler_env.envs.locomotion import check_goal
    from crawler_env.model.params import RobotParams
    from crawler_env.runs.crawl import gait_settings

    def wrap(a: float) -> float:
        return (a + math.pi) % (2.0 * math.pi) - math.pi

    params = RobotParams()
    settings = gait_settings(params, stage_time_s, 0.2)
    x, y, heading_deg = goal
    check_goal(goal, float(sum(params.l0_m)))
    distance, heading = math.hypot(x, y), math.radians(heading_deg)
    bearing = math.atan2(y, x) if distance > Goto.approach_m else heading
    turn = abs(wrap(bearing)) + abs(wrap(heading - bearing))
    gait_class: Any = GAITS[gait].gait_class  # a goal-seeking gait: it has least_time_s
    least = gait_class.least_time_s(settings, distance, turn)
    if least > max_time_s:
        raise ValueError(
            f"goal ({x:g}, {y:g}, {heading_deg:g}°) needs at least {least:.0f} s "
            f"of simulated time; --max-time is {max_time_s:g} s"
        )

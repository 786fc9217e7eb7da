"""``crawler optimize-gait``: the fastest gait of a template within the slip bound."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EVAL_WALL_S = 0.5
"""Wall time of one gait evaluation (3 cycles) on one core of this machine, for the estimate."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from controllers.gait.templates import TEMPLATES
    from crawler_env.cli import add_robot_argument
    from crawler_env.common.budget import add_bounded
    from crawler_env.runs.batch import add_backend_arguments
    from crawler_env.sweeps import optimize_gait as opt

    lines = "; ".join(f"{name}: {t.description}" for name, t in TEMPLATES.items())
    p = subparsers.add_parser(
        "optimize-gait",
        help="CMA-ES over a gait template in physics, under the slip bound",
        description=(
            "Search a parameterised gait in closed-loop MuJoCo with CMA-ES (the cma "
            "package): each candidate crawls 3 cycles from the start, and counts only when "
            "every fixed support stays within 0.5 % of l^0 (with --robust: within 1 % on "
            "the corners ±30 % of f_max, f_min and the masses, and 0.5 % on the nominal "
            f"plant). Templates: {lines}. Writes DIR/<gait>.json (a gait file for crawler "
            "crawl --gait-file), history.csv and convergence.png. Ctrl-C keeps the best "
            "gait found so far (exit code 130). Exit code 0 with a feasible gait, 1 without, 2 "
            "for bad options."
        ),
    )
    p.add_argument("--gait", choices=sorted(TEMPLATES), required=True, help="the template")
    p.add_argument(
        "--objective",
        choices=opt.OBJECTIVES,
        default=None,
        help="speed (BL/s, the default of a straight template), turn-rate (deg/s, the "
        "turn's default) or cost-of-transport (minimised)",
    )
    add_robot_argument(p)
    add_bounded(
        p,
        "--budget",
        type=int,
        lo=2,
        hi=opt.MAX_BUDGET,
        default=200,
        metavar="N",
        help="gait evaluations at most, every plant counting, in {range} (default 200)",
    )
    add_bounded(
        p,
        "--seed",
        type=int,
        lo=0,
        hi=2**31 - 1,
        default=0,
        metavar="N",
        help="CMA-ES seed, in {range} (default 0)",
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="evaluate every candidate on the nominal plant and 8 perturbed ones",
    )
    add_bounded(
        p,
        "--robust-level",
        type=float,
        lo=0.0,
        hi=opt.MAX_ROBUST_LEVEL,
        default=None,
        metavar="L",
        help="with --robust: the corners ±L of f_max, f_min and the masses, in {range} "
        f"(default {opt.ROBUST_LEVEL:g})",
    )
    add_bounded(
        p,
        "--floor",
        type=float,
        lo=0.0,
        hi=opt.MAX_ROBUST_LEVEL,
        default=None,
        metavar="REL",
        help="with --robust: every plant on an uneven floor, its patches' friction "
        "× U[1 − REL, 1 + REL], in {range} (default 0)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/optimize_gait"),
        metavar="DIR",
        help="output folder (default out/optimize_gait)",
    )
    p.add_argument("--name", default=None, help="the gait's name (default: <template>-opt)")
    p.add_argument(
        "--start",
        type=Path,
        default=None,
        metavar="FILE",
        help="start from the values of a gait file this command wrote for the same template "
        "(default: the template's defaults)",
    )
    add_backend_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object of the result")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from controllers.gait.templates import TEMPLATES
    from crawler_env.cli import robot_from_args
    from crawler_env.common.budget import announce, progress
    from crawler_env.model.params import RobotParams
    from crawler_env.runs.batch import backend_from_args
    from crawler_env.sweeps import optimize_gait as opt

    try:
        import cma  # noqa: F401
    except ImportError:
        raise ValueError(
            "crawler optimize-gait needs the cma package: "
            "pip install 'telescopic-crawler[optimize]'"
        ) from None
    template = TEMPLATES[args.gait]
    objective = args.objective or template.objectives[0]
    if not args.robust and (args.robust_level is not None or args.floor is not None):
        raise ValueError("--robust-level and --floor go with --robust")
    level = opt.ROBUST_LEVEL if args.robust_level is None else args.robust_level
    floor = 0.0 if args.floor is None else args.floor
    # before any work: nothing written
    plants = len(opt.check_search(args.gait, objective, args.budget, args.robust, level, floor))
    robot = robot_from_args(args) or RobotParams()
    start = None
    if args.start is not None:
        from crawler_env.runs.gait_file import read_gait_file

        found = read_gait_file(args.start).found
        if found.get("template") != args.gait or not isinstance(found.get("values"), dict):
            raise ValueError(
                f"--start {args.start}: not a gait file optimize-gait wrote for the "
                f"{args.gait} template (its found.template is {found.get('template')!r})"
            )
        start = found["values"]
    backend = backend_from_args(args)
    name = args.name or f"{args.gait}-opt"
    workers = max(1, getattr(backend, "workers", 1) or 1)
    announce(
        "crawler optimize-gait",
        f"{args.budget} evaluations of {args.gait} for {objective}, about "
        f"{args.budget * opt_wall(template) / workers / 60:.1f} min on {workers} worker(s)",
    )
    args.out.mkdir(parents=True, exist_ok=True)
    bar = progress(total=args.budget, desc="optimize-gait", unit="gait")
    best: list[float] = []

    def tick(e) -> None:
        bar.update(plants)
        if e.feasible:
            v = opt.value_of(e.measures, objective)
            if not best or (v < best[0] if objective == "cost-of-transport" else v > best[0]):
                best[:] = [v]
            bar.set_postfix(best=f"{best[0]:.4g}")

    result = opt.OptimizationResult(args.gait, objective, robot, args.robust, level, floor)
    try:
        with bar:
            opt.optimize(
                args.gait,
                objective,
                robot=robot,
                budget=args.budget,
                backend=backend,
                robust=args.robust,
                robust_level=level,
                floor_rel=floor,
                seed=args.seed,
                start=start,
                on_evaluation=tick,
                result=result,
            )
    finally:  # what was measured is written even if the search fails
        summary = _write(args, result, objective, name)
    if args.json:
        print(json.dumps(summary))
    else:
        _print(summary, objective)
    if result.interrupted:
        from crawler_env.cli import INTERRUPTED

        return INTERRUPTED
    return 0 if result.best is not None else 1


def _write(args: argparse.Namespace, result, objective: str, name: str) -> dict:
    """history.csv, convergence.png, the gait file and summary.json of ``result``."""
    from crawler_env.common.io import atomic_open
    from crawler_env.runs.gait_file import write_gait_file
    from crawler_env.sweeps import optimize_gait as opt

    if result.interrupted:
        announce = "interrupted: keeping the best gait found so far"
        print(f"crawler optimize-gait: {announce}", file=sys.stderr)
    first = next(iter(result.evaluations), None)
    outputs = {"history": str(opt.write_history(result, args.out / "history.csv"))}
    if result.evaluations:
        outputs["convergence"] = str(
            opt.plot_convergence(
                result,
                args.out / "convergence.png",
                None if first is None else opt.value_of(first.measures, objective),
            )
        )
    gait_file = result.gait_file(name)
    if gait_file is not None:
        outputs["gait_file"] = str(write_gait_file(gait_file, args.out / f"{name}.json"))
    plants = result.plants
    summary = {
        "template": args.gait,
        "objective": objective,
        "robust": args.robust,
        "evaluations": len(result.evaluations),
        "interrupted": result.interrupted,
        "wall_s": result.wall_s,
        "evaluations_per_minute": 60.0
        * len(result.evaluations)
        * plants
        / max(result.wall_s, 1e-9),
        "template_default": None if first is None else _public(first),
        "best": None if result.best is None else _public(result.best),
        "outputs": outputs,
    }
    with atomic_open(args.out / "summary.json") as fh:
        json.dump(summary, fh, indent=2)
    return summary


def opt_wall(template) -> float:
    return EVAL_WALL_S * (2.0 if template.objectives == ("turn-rate",) else 1.0)


def _public(e) -> dict:
    return {"values": e.values, "measures": e.measures, "feasible": e.feasible}


def _print(s: dict, objective: str) -> None:
    for key in ("template_default", "best"):
        e = s[key]
        if e is None:
            print(f"  {key:13s}: none feasible")
            continue
        m = e["measures"]
        print(
            f"  {key:13s}: {m['speed']:.4f} BL/s, {m['turn_rate']:.2f} deg/s, slip "
            f"{100 * m['slip']:.3f} %, CoT {m['cot']:.4f}"
            + ("" if e["feasible"] else " (infeasible)")
        )
    print(
        f"crawler optimize-gait: {s['evaluations']} evaluations in {s['wall_s']:.0f} s "
        f"({s['evaluations_per_minute']:.0f}/min); wrote {', '.join(s['outputs'].values())}"
    )

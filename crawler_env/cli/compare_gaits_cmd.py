"""``crawler compare-gaits``: the gait block against the RL policy on the locomotion envs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

DEFAULT = ["gait", "rl"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from crawler_env.control.registry import controller_names
    from crawler_env.runs.batch import add_backend_arguments

    names = both_tasks(controller_names)
    p = subparsers.add_parser(
        "compare-gaits",
        help="gait block vs RL on the forward task and held-out goals",
        description=(
            "Run each controller on the forward task (CrawlerLocomotion-v0, 20 s) and on "
            "held-out goals (CrawlerGoal-v0, 60 s; drawn with a fixed seed from the env's "
            "distribution), then on a grid of goal positions (heading 0). Reports success, "
            "BL/s, BL per switch cycle, cost of transport, max slip of the fixed supports, "
            "energy and time; writes compare_gaits.md, compare_gaits.json, "
            "goal_success_maps.png, support_patterns.png (the support-switching pattern "
            "each controller uses on the forward task) and a Rerun recording of each "
            "controller's forward episode, <name>_forward.rrd."
        ),
    )
    add_goal_set_arguments(
        p,
        names,
        DEFAULT,
        goals_help="held-out goals per controller, in {range} (default 40; a goal episode "
        "takes about 0.5 s with the gait block, 9 s with the RL policy, whose "
        "episodes run their full 60 s)",
        map_help="spacing of the success maps' goal grid [BL], in {range} (default 0.8; "
        "3 skips the maps but for a few cells)",
    )
    p.add_argument(
        "--forward-model",
        type=Path,
        default=None,
        metavar="PATH",
        help="rl only: the policy for the forward task (default: the shipped one)",
    )
    p.add_argument(
        "--goal-model",
        type=Path,
        default=None,
        metavar="PATH",
        help="rl only: the policy for the goal task (default: the shipped one)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/compare_gaits"),
        metavar="DIR",
        help="output folder, created if missing (default out/compare_gaits)",
    )
    add_backend_arguments(p)
    p.set_defaults(func=run)


def add_goal_set_arguments(
    p: argparse.ArgumentParser,
    names: list[str],
    default: list[str],
    *,
    goals_help: str,
    map_help: str,
) -> None:
    """``--controllers``, ``--goals`` and ``--map-step``: who runs, on how many held-out goals
    and on which success map (``compare-gaits`` and ``compare-goals``)."""
    from crawler_env.common.budget import add_bounded

    p.add_argument(
        "--controllers",
        default=",".join(default),
        metavar="LIST",
        help=f"comma-separated, of {names} (default {','.join(default)})",
    )
    add_bounded(p, "--goals", type=int, lo=1, hi=2000, default=40, metavar="N", help=goals_help)
    add_bounded(
        p,
        "--map-step",
        type=float,
        lo=0.25,
        hi=3.0,
        default=0.8,
        metavar="BL",
        help=map_help,
    )


def both_tasks(controller_names) -> list[str]:
    """The controllers that run on the forward task and the goal task (``crawler
    compare-goals`` takes the goal-only ones)."""
    forward = set(controller_names("CrawlerLocomotion-v0"))
    return [n for n in controller_names("CrawlerGoal-v0") if n in forward]


def run(args: argparse.Namespace) -> int:
    from crawler_env.common.io import atomic_open
    from crawler_env.control.registry import controller_names, load_controller, takes_model
    from crawler_env.runs import locomotion_eval as le
    from crawler_env.runs.batch import backend_from_args, run_batch

    allowed = both_tasks(controller_names)
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    unknown = [n for n in names if n not in allowed]
    if not names or unknown:
        raise ValueError(
            f"--controllers: unknown {unknown or args.controllers!r}; allowed: {allowed}"
        )
    models = {"forward": args.forward_model, "goal": args.goal_model}
    for name in names:  # a missing policy fails before any work
        for task, env_id in (("forward", "CrawlerLocomotion-v0"), ("goal", "CrawlerGoal-v0")):
            load_controller(name, models[task] if takes_model(name) else None, env=env_id)
    backend = backend_from_args(args)
    goals, grid = le.held_out_goals(args.goals), le.map_goals(step_bl=args.map_step)
    jobs = []
    for name in names:
        own = {
            f"{task}_model": None if path is None or not takes_model(name) else str(path)
            for task, path in models.items()
        }
        jobs += le.jobs_for(name, goals + grid, **own)
    args.out.mkdir(parents=True, exist_ok=True)
    results = run_batch(le.run_job, jobs, backend=backend, progress="episodes")
    summaries, maps, held_out = {}, {}, {}
    goal_set, grid_set = set(goals), set(grid)
    for name in names:
        mine = [r for r in results if r.controller == name]
        held = [r for r in mine if r.goal is None or tuple(r.goal) in goal_set]
        held_out[name] = held
        maps[name] = [r for r in mine if r.goal is not None and tuple(r.goal) in grid_set]
        summaries[name] = le.summarize(held)
    forward_model = {
        name: None if models["forward"] is None or not takes_model(name) else str(models["forward"])
        for name in names
    }
    patterns = {name: le.support_pattern(name, forward_model[name]) for name in names}
    recordings = []
    try:
        import crawler_env.viz.recording  # noqa: F401
    except ImportError as exc:
        print(f"crawler compare-gaits: no recordings ({exc})")
    else:
        for name in names:
            path = args.out / f"{name}_forward.rrd"
            le.record_forward(name, rrd_path=path, model=forward_model[name])
            recordings.append(path.name)
    table = format_table(summaries)
    with atomic_open(args.out / "compare_gaits.md") as fh:
        fh.write(f"# The gait block and the RL policy on the locomotion envs\n\n{table}\n")
    with atomic_open(args.out / "compare_gaits.json") as fh:
        json.dump(
            {
                "summaries": summaries,
                "goals": goals,
                "episodes": {n: le.as_dicts(e) for n, e in held_out.items()},
                "maps": {n: le.as_dicts(e) for n, e in maps.items()},
            },
            fh,
            indent=1,
        )
    le.plot_maps(maps, args.out / "goal_success_maps.png")
    le.plot_patterns(patterns, args.out / "support_patterns.png")
    print(table)
    print(
        f"crawler compare-gaits: wrote {args.out}/compare_gaits.md, compare_gaits.json, "
        "goal_success_maps.png, support_patterns.png" + "".join(f", {r}" for r in recordings)
    )
    return 0


def format_table(summaries: dict[str, dict]) -> str:
    """Markdown: one row per controller and task."""

    def f(v, fmt: str) -> str:
        return "–" if v is None else format(v, fmt)

    rows = [
        "| controller | task | success | BL/s | BL per switch cycle | cost of transport "
        "| max slip fixed [% l0] | energy [J] | time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in summaries.items():
        if "forward" in s:
            v = s["forward"]
            rows.append(
                f"| {name} | forward (20 s) | – | {f(v['speed_bl_per_s'], '.3f')} | "
                f"{f(v['bl_per_switch_cycle'], '.3f')} | "
                f"{f(v['cost_of_transport'], '.3f')} | "
                f"{f(100 * v['max_slip_fixed_rel'], '.2f')} | "
                f"{f(v['energy_j'], '.2f')} | {f(v['time_s'], '.1f')} |"
            )
        if "goal" in s:
            v = s["goal"]
            rows.append(
                f"| {name} | {v['episodes']} goals | {v['success_rate']:.0%} "
                f"({v['success_within_slip_rate']:.0%} within 1 % slip) | "
                f"{f(v['speed_bl_per_s'], '.3f')} | "
                f"{f(v['bl_per_switch_cycle'], '.3f')} | "
                f"{f(v['cost_of_transport'], '.3f')} | "
                f"{f(100 * v['max_slip_fixed_rel'], '.2f')} | "
                f"{f(v['energy_j'], '.2f')} | {f(v['time_to_goal_s'], '.1f')} |"
            )
    return "\n".join(rows)

"""``crawler evaluate``: held-out evaluation of the analytic or the RL controller."""

from __future__ import annotations

import argparse
import json

from crawler_env.cli import add_controller_arguments
from crawler_env.common.budget import add_bounded


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "evaluate", help="evaluate a controller on the held-out task set, by corrector region",
        description="Run a controller on the held-out tasks (drawn with a fixed seed from the "
                    "paper's family, the same number from each corrector region 2, 1, 3, 4) and "
                    "report success rate, final angle error, final length error, max slip of "
                    "the fixed supports, energy and episode time, overall and per region.")
    from crawler_env.runs.batch import add_backend_arguments

    add_controller_arguments(p, required=True)
    add_backend_arguments(p)
    add_episodes_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def add_episodes_argument(p: argparse.ArgumentParser) -> None:
    """``--episodes N``: held-out episodes, split over the four corrector regions."""
    from crawler_env.runs.evaluation import MAX_PER_REGION

    add_bounded(p, "--episodes", type=int, lo=4, hi=4 * MAX_PER_REGION, default=100,
                metavar="N",
                help="held-out episodes, split evenly over the 4 regions (one each at least), "
                     "in {range}: 10000 take about 20 min with the analytic controller, 75 min "
                     "with the RL policy (default 100)")


def announce_episodes(command: str, controllers: list[str], episodes: int,
                      workers: int | None = 1) -> None:
    """Print how long ``episodes`` per controller will take on ``workers`` (measured
    per-episode times on one core)."""
    from controllers.validation import format_duration
    from crawler_env.common.budget import announce, format_megabytes
    from crawler_env.control.registry import CONTROLLERS

    seconds = sum(CONTROLLERS[name].episode_s for name in controllers) * episodes
    seconds /= max(1, workers or 1)
    memory = max(CONTROLLERS[name].memory_bytes for name in controllers)
    if seconds > 10.0:
        announce(command, f"{episodes} episodes x {len(controllers)} controller(s): about "
                 f"{format_duration(seconds)} and {format_megabytes(memory)} of memory")


def run(args: argparse.Namespace) -> int:
    from crawler_env.control.registry import load_controller
    from crawler_env.runs.batch import backend_from_args
    from crawler_env.runs.evaluation import evaluate_controller, held_out_tasks, summarize

    backend = backend_from_args(args)
    load_controller(args.controller, args.model)  # a missing model fails before any work
    announce_episodes("crawler evaluate", [args.controller], 4 * (args.episodes // 4),
                      backend.workers)
    tasks = held_out_tasks(n_per_region=args.episodes // 4)
    summary = summarize(evaluate_controller(args.controller, tasks, model=args.model,
                                            backend=backend,
                                            progress=False if args.json else "evaluating"))
    summary = {"controller": args.controller, **summary}
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"crawler evaluate: {args.controller} controller, {len(tasks)} held-out episodes")
    print(format_table({args.controller: summary}))
    return 0


METRICS = (
    ("success_rate", "success", "{:.0%}"),
    ("mean_final_phi_error_deg", "φ err [deg]", "{:.2f}"),
    ("mean_final_l_error_rel", "l err [% l0]", "{:.2%}"),
    ("mean_max_slip_fixed_rel", "slip [% l0]", "{:.2%}"),
    ("mean_energy_j", "energy [J]", "{:.3f}"),
    ("mean_episode_time_s", "time [s]", "{:.2f}"),
)


def format_table(summaries: dict[str, dict]) -> str:
    """A markdown table: one row per (controller, region), one column per metric."""
    head = "| controller | region | episodes | " + " | ".join(m[1] for m in METRICS) + " |"
    lines = [head, "|" + "---|" * (3 + len(METRICS))]
    for name, s in summaries.items():
        for region, stats in [("all", s["overall"]), *s["by_region"].items()]:
            if not stats.get("episodes"):
                continue
            cells = [fmt.format(stats[key]) for key, _, fmt in METRICS]
            lines.append(f"| {name} | {region} | {stats['episodes']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)

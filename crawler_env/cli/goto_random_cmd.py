"""``crawler goto-random``: the goal-seeking gait block on seeded random goals."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from controllers.gait.catalogue import SETTLE_S, STAGE_TIME_S
    from crawler_env.common.budget import add_bounded
    from crawler_env.runs.batch import add_backend_arguments
    from crawler_env.runs.crawl import GOTO_GAITS

    p = subparsers.add_parser(
        "goto-random",
        help="crawler goto on N seeded random goals: success rate and time",
        description=(
            f"Run crawler goto (--gait, default goto-planned; stage time {STAGE_TIME_S:g} s, "
            f"settle {SETTLE_S:g} s, 180 s allowed) to N "
            "goals drawn with --seed: distance uniform in [0.25, 2.95] BL, bearing and "
            "heading uniform. Reached: within 1 % of BL and 1°. Prints the success rate, "
            "the mean simulated time and the largest slip of a fixed support; writes "
            "goto_random.json (every goal's goto object) and goto_random.png (the goals, "
            "reached or not). Exit code 0 when every goal is reached, 1 otherwise."
        ),
    )
    add_bounded(
        p,
        "--goals",
        type=int,
        lo=1,
        hi=10_000,
        default=20,
        metavar="N",
        help="goals, in {range} (default 20; about 1 s each on one core)",
    )
    add_bounded(
        p,
        "--seed",
        type=int,
        lo=0,
        hi=2**32 - 1,
        default=2020,
        help="seed of the goals, in {range} (default 2020, the test's)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/goto_random"),
        metavar="DIR",
        help="output folder, created if missing (default out/goto_random)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the summary as one JSON object (success rate, times, slip, "
        "the files written) instead of text",
    )
    p.add_argument(
        "--gait",
        choices=GOTO_GAITS,
        default=GOTO_GAITS[0],
        help=f"the goal-seeking gait, as crawler goto's --gait (default {GOTO_GAITS[0]})",
    )
    add_backend_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import functools

    import numpy as np

    from crawler_env.common.io import atomic_open
    from crawler_env.runs.batch import backend_from_args, run_batch
    from crawler_env.runs.crawl import GOTO_TOL_BL, GOTO_TOL_DEG, goto_item, random_goals

    backend = backend_from_args(args)
    goals = random_goals(args.goals, args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    results = run_batch(
        functools.partial(goto_item, gait=args.gait), goals, backend=backend, progress="goals"
    )
    with atomic_open(args.out / "goto_random.json") as fh:
        json.dump(
            {"seed": args.seed, "gait": args.gait, "goals": goals, "results": results}, fh, indent=1
        )
    _plot(goals, results, args.out / "goto_random.png", args.gait)
    reached = [r for r in results if r["reached"]]
    if args.json:
        print(
            json.dumps(
                {
                    "gait": args.gait,
                    "goals": len(goals),
                    "reached": len(reached),
                    "success_rate": len(reached) / len(goals),
                    "mean_sim_time_s": float(np.mean([r["sim_time_s"] for r in reached]))
                    if reached
                    else None,
                    "max_slip_fixed_rel": max(r["max_slip_fixed_rel"] for r in results),
                    "tolerance": {"position_bl": GOTO_TOL_BL, "heading_deg": GOTO_TOL_DEG},
                    "outputs": {
                        "json": str(args.out / "goto_random.json"),
                        "plot": str(args.out / "goto_random.png"),
                    },
                }
            )
        )
        return 0 if len(reached) == len(goals) else 1
    print(
        f"crawler goto-random ({args.gait}): {len(reached)} of {len(goals)} goals reached "
        f"({100 * len(reached) / len(goals):.0f} %) to {100 * GOTO_TOL_BL:g} % of BL and "
        f"{GOTO_TOL_DEG:g}°"
    )
    if reached:
        print(
            f"  mean simulated time {np.mean([r['sim_time_s'] for r in reached]):.1f} s, "
            f"mean stages {np.mean([r['stages_run'] for r in reached]):.1f}, largest "
            f"position error {1e3 * max(r['position_error_m'] for r in reached):.2f} mm, "
            f"heading error {max(r['heading_error_deg'] for r in reached):.2f}°"
        )
    print(
        f"  largest slip of a fixed support "
        f"{100 * max(r['max_slip_fixed_rel'] for r in results):.3f} % of l0"
    )
    print(
        f"crawler goto-random: wrote {args.out / 'goto_random.json'} and "
        f"{args.out / 'goto_random.png'}"
    )
    return 0 if len(reached) == len(goals) else 1


def _plot(goals, results, path: Path, gait: str) -> None:
    import math

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crawler_env.common.io import atomic_path

    fig, ax = plt.subplots(figsize=(5, 5))
    for (x, y, h), r in zip(goals, results, strict=True):
        color = "tab:green" if r["reached"] else "tab:red"
        ax.arrow(
            x,
            y,
            0.06 * math.cos(math.radians(h)),
            0.06 * math.sin(math.radians(h)),
            width=0.006,
            color=color,
        )
    ax.plot([-0.3, 0.3], [0, 0], "k-", lw=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    reached = sum(r["reached"] for r in results)
    ax.set_title(
        f"crawler goto --gait {gait}: {reached} of {len(goals)} goals reached (green)",
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)

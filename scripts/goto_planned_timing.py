#!/usr/bin/env python3
"""goto-planned's crawl timing: the share of the fixed support's cone and the settle, each
pair on the 40 held-out goals of ``crawler compare-goals`` and the 20 of ``crawler
goto-random`` (the table of ``controllers.gait.planned_goto.GOTO_SETTLE_S``).

Prints, per pair: goals reached, the mean simulated time over the 40 and over the 20, the
largest slip of a fixed support in any stage and how many goals had one above 1 % of l^0.

Usage: python scripts/goto_planned_timing.py [--pairs USE:SETTLE ...] [--workers N | --ray]
"""

import json

from controllers.gait.planned_goto import PlannedGoto
from controllers.gait.primitives import crawl_timing
from crawler_env.cli import OneLineParser
from crawler_env.common.budget import announce, parse_args
from crawler_env.runs.batch import add_backend_arguments, backend_from_args, run_batch
from crawler_env.runs.crawl import random_goals, run_gait
from crawler_env.runs.locomotion_eval import held_out_goals

GOALS = held_out_goals(40) + random_goals(20, 2020)
PAIRS = ("0.7:none", "0.6:none", "0.7:0.05", "0.8:0.05", "0.8:0.1", "0.85:0.05")


def _timing(pair: str):
    use, settle = pair.split(":")
    return crawl_timing(float(use), None if settle == "none" else float(settle))


def one(job: tuple[str, tuple[float, float, float]]) -> dict:
    """One goal with one pair: reached, time, the largest slip of a fixed support."""
    pair, goal = job
    timing = _timing(pair)
    r = run_gait(
        "goto-planned",
        goal=goal,
        max_time_s=60.0,
        gait_factory=lambda s, g: PlannedGoto(s, goal=g, timing=timing),
    )
    slip = max((s.max_slip_fixed_rel for s in r.stages if not s.impossible), default=0.0)
    return {"reached": bool(r.reached), "time_s": float(r.t_s[-1]), "max_slip_rel": slip}


if __name__ == "__main__":
    parser = OneLineParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--pairs",
        nargs="+",
        default=list(PAIRS),
        metavar="USE:SETTLE",
        help="share of the cone in (0, 1] and settle [s] or 'none' (inchworm-fast's); "
        f"default {' '.join(PAIRS)}",
    )
    add_backend_arguments(parser)
    args = parse_args(parser)
    backend = backend_from_args(args)
    for pair in args.pairs:  # bad input before any work
        try:
            _timing(pair)
        except ValueError as exc:
            parser.error(f"--pairs {pair!r}: {exc} (USE:SETTLE, e.g. 0.8:0.05)")
    announce(
        "goto_planned_timing",
        f"{len(args.pairs)} pairs x {len(GOALS)} goals: about "
        f"{len(args.pairs) * len(GOALS) * 1.4 / backend.workers / 60:.0f} min {backend.describe()}",
    )
    jobs = [(pair, goal) for pair in args.pairs for goal in GOALS]
    results = run_batch(one, jobs, backend=backend, progress="goals")
    n = len(GOALS)
    for i, pair in enumerate(args.pairs):
        rows = results[i * n : (i + 1) * n]
        slips = [r["max_slip_rel"] for r in rows]
        print(
            json.dumps(
                {
                    "pair": pair,
                    "reached": sum(r["reached"] for r in rows),
                    "goals": n,
                    "mean_time_40_s": sum(r["time_s"] for r in rows[:40]) / 40,
                    "mean_time_20_s": sum(r["time_s"] for r in rows[40:]) / 20,
                    "max_slip_pct": 100 * max(slips),
                    "above_1pct": sum(s > 0.01 for s in slips),
                }
            )
        )

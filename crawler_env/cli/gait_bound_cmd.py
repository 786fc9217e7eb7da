"""``crawler gait-bound``: what the supports' friction allows this robot, and gaits against it."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from crawler_env.cli import add_robot_argument

    p = subparsers.add_parser(
        "gait-bound",
        help="upper bound on the straight speed (and an estimate of the turn rate)",
        description=(
            "Compute an upper bound on the straight speed of this robot within the slip "
            "bound, from the supports' friction and normal forces and the drives' strokes "
            "(controllers.gait.bound; derivation in docs/gaits.md): v ≤ max_S "
            "sqrt(ΔY_max(S) A(S)) / (2 M) over every pattern S of fixed supports. It bounds "
            "every straight gait whose chain is at rest when its pads switch; for a gait "
            "that coasts or bends its chain it is an estimate. The turn rate is an estimate "
            "of the step pattern at its minimum-time stages, not a bound. With --gaits or "
            "--gait-file, runs each gait 3 cycles and prints a table of it against them."
        ),
    )
    add_robot_argument(p)
    p.add_argument(
        "--gaits",
        default="",
        metavar="A,B",
        help="gaits by name (crawler crawl --list) to run 3 cycles against the bound",
    )
    p.add_argument(
        "--gait-file",
        type=Path,
        nargs="*",
        default=[],
        metavar="FILE",
        help="gait files (made for this robot) to run 3 cycles against the bound",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def bound_report(params) -> dict:
    """The bound, its pattern table and the turn estimate for ``params``."""
    from controllers.gait.bound import straight_speed_bound
    from controllers.gait.templates import turn_rate_estimate
    from crawler_env.model.lumped import lumped_chain
    from crawler_env.runs.crawl import gait_settings
    from crawler_env.sweeps.optimize_gait import SLIP_BOUND_REL

    chain = lumped_chain(params)
    bl = params.body_length_m
    slip_m = SLIP_BOUND_REL * float(sum(params.l0_m)) / 3.0
    b = straight_speed_bound(chain, slip_allowance_m=slip_m)
    turn = turn_rate_estimate(chain, gait_settings(params, 1.3, 0.2))
    return {
        "speed_bound_m_s": b["speed_m_s"],
        "speed_bound_body_lengths_per_s": b["speed_m_s"] / bl,
        "pattern": ["fixed" if f else "free" for f in b["pattern"]],
        "patterns": b["patterns"],
        "turn_rate_estimate_deg_s": turn["turn_rate_deg_s"],
        "turn_estimate": turn,
        "chain": {
            "mass_kg": list(chain.mass_kg),
            "load_n": list(chain.load_n),
            "f_max": chain.f_max,
            "f_min": chain.f_min,
        },
    }


def gait_row(name: str, summary: dict, report: dict) -> dict:
    """One gait's measures (3 cycles from the start) against the bound."""
    speed = summary["speed_body_lengths_per_s"]
    rate = abs(summary["heading_change_deg_per_cycle"]) * summary["cycles"] / summary["sim_time_s"]
    return {
        "name": name,
        "body_lengths_per_cycle": summary["body_lengths_per_cycle"],
        "speed_body_lengths_per_s": speed,
        "turn_rate_deg_s": rate,
        "max_slip_fixed_rel": summary["max_slip_fixed_rel"],
        "friction_use": max((st["friction_use"] for st in summary["stages"]), default=0.0),
        "cost_of_transport": summary["cost_of_transport"],
        "speed_over_bound": speed / report["speed_bound_body_lengths_per_s"],
        "turn_over_estimate": rate / report["turn_rate_estimate_deg_s"],
        "stopped": summary["stopped"],
    }


def run(args: argparse.Namespace) -> int:
    from controllers.gait.catalogue import GAITS
    from crawler_env.cli import robot_from_args
    from crawler_env.model.params import RobotParams
    from crawler_env.runs.crawl import run_gait
    from crawler_env.runs.gait_file import read_gait_file, run_gait_file

    params = robot_from_args(args) or RobotParams()
    names = [g.strip() for g in args.gaits.split(",") if g.strip()]
    allowed = sorted(n for n, e in GAITS.items() if not e.seeks_goal)
    for n in names:
        if n not in allowed:
            raise ValueError(f"--gaits: unknown gait {n!r}; allowed: {allowed}")
    files = [read_gait_file(f) for f in args.gait_file]  # every file checked before any run
    for f in files:
        f.check_robot(params)
    report = bound_report(params)
    gaits = [
        gait_row(n, run_gait(n, cycles=3, env_kwargs={"robot_params": params}).summary(), report)
        for n in names
    ]
    gaits += [gait_row(f.name, run_gait_file(f, cycles=3).summary(), report) for f in files]
    report["gaits"] = gaits
    if args.json:
        print(json.dumps(report))
        return 0
    print(
        f"crawler gait-bound: straight speed ≤ {report['speed_bound_body_lengths_per_s']:.3f} "
        f"BL/s ({report['speed_bound_m_s']:.3f} m/s; pattern {'/'.join(report['pattern'])}); "
        f"turn rate ≈ {report['turn_rate_estimate_deg_s']:.1f} deg/s (an estimate)"
    )
    for row in sorted(report["patterns"], key=lambda r: -r["speed_m_s"]):
        fixed = "".join("F" if f else "." for f in row["fixed"])
        print(
            f"  {fixed}  ΔY_max {row['first_moment_kgm']:.4f} kg m  A {row['force_n']:.3f} N  "
            f"→ {row['speed_m_s'] / params.body_length_m:.3f} BL/s"
        )
    if gaits:
        print(
            "\n| gait | BL/cycle | BL/s | deg/s | max slip fixed [% l^0] | friction use | CoT "
            "| BL/s / bound | deg/s / estimate |\n|---|---|---|---|---|---|---|---|---|"
        )
    for g in gaits:
        cot = g["cost_of_transport"]
        print(
            f"| {g['name']} | {g['body_lengths_per_cycle']:.3f} | "
            f"{g['speed_body_lengths_per_s']:.3f} | {g['turn_rate_deg_s']:.1f} | "
            f"{100 * g['max_slip_fixed_rel']:.2f} | {g['friction_use']:.2f} | "
            f"{'–' if cot is None else f'{cot:.3f}'} | {100 * g['speed_over_bound']:.0f} % | "
            f"{100 * g['turn_over_estimate']:.0f} % |"
            + ("" if g["stopped"] is None else f" stopped: {g['stopped']}")
        )
    return 0

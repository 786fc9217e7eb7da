"""``crawler gait-bound``: what the supports' friction allows this robot, and gaits against it."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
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
            "of the step pattern at its minimum-time stages, not a bound. With --gait-file, "
            "runs each file 3 cycles and reports gait/bound."
        ),
    )
    p.add_argument(
        "--robot",
        type=Path,
        default=None,
        metavar="FILE",
        help="a JSON or TOML file of RobotParams fields (default: the default robot)",
    )
    p.add_argument(
        "--gait-file",
        type=Path,
        nargs="*",
        default=[],
        metavar="FILE",
        help="gait files to run against the bound (made for this robot)",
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


def run(args: argparse.Namespace) -> int:
    from crawler_env.model.params import RobotParams, load_robot_file
    from crawler_env.runs.gait_file import read_gait_file, run_gait_file

    params = RobotParams() if args.robot is None else load_robot_file(args.robot)
    files = [read_gait_file(f) for f in args.gait_file]  # every file checked before any run
    for f in files:
        f.check_robot(params)
    report = bound_report(params)
    gaits = []
    for path, f in zip(args.gait_file, files, strict=True):
        s = run_gait_file(f, cycles=3).summary()
        speed = s["speed_body_lengths_per_s"]
        rate = abs(s["heading_change_deg_per_cycle"]) * 3 / s["sim_time_s"]
        gaits.append(
            {
                "gait_file": str(path),
                "name": f.name,
                "speed_body_lengths_per_s": speed,
                "turn_rate_deg_s": rate,
                "max_slip_fixed_rel": s["max_slip_fixed_rel"],
                "speed_over_bound": speed / report["speed_bound_body_lengths_per_s"],
                "turn_over_estimate": rate / report["turn_rate_estimate_deg_s"],
            }
        )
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
    for g in gaits:
        print(
            f"  {g['name']}: {g['speed_body_lengths_per_s']:.4f} BL/s = "
            f"{100 * g['speed_over_bound']:.1f} % of the bound, {g['turn_rate_deg_s']:.2f} deg/s,"
            f" slip {100 * g['max_slip_fixed_rel']:.3f} %"
        )
    if not math.isfinite(report["speed_bound_m_s"]):
        return 1
    return 0

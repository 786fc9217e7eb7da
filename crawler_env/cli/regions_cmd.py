"""``crawler regions``: the boundaries k_2-1, k_1-3, k_3-4 of Fig. 9 for one p."""

from __future__ import annotations

import argparse
import json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "regions", help="region boundaries k21 >= k13 >= k34 over φ* (Fig. 9)",
        description="For the paper's experiment with ratio p, compute over a grid of φ* the "
                    "smallest Δl_1m for which link-2 correction suffices (k21), no link-3 "
                    "correction is needed (k13), and the motion is possible (k34). Values are "
                    "Δl_1m in units of l^0, capped at 1 (1 also where Δl_1m = 1 is not enough).")
    p.add_argument("--p", type=float, required=True, metavar="P",
                   help="ratio p = Δl_1m / Δl_2m (eq. 47), > 0")
    p.add_argument("--phi-star-min", type=float, default=10.0, metavar="DEG",
                   help="first φ* of the grid, degrees in (0, 180) (default: 10)")
    p.add_argument("--phi-star-max", type=float, default=170.0, metavar="DEG",
                   help="last φ* of the grid (kept when on the grid), degrees in (0, 180), "
                        ">= --phi-star-min (default: 170)")
    p.add_argument("--step", type=float, default=1.0, metavar="DEG",
                   help="grid step in degrees, > 0 (default: 1)")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="samples of the motion per task, >= 3 (default: 401, accurate to "
                        "better than 3e-5)")
    p.add_argument("--tol", type=float, default=1e-4,
                   help="accuracy of the boundaries in Δl_1m, in [1e-12, 0.1] (default: 1e-4)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object with equal-length lists phi_star_deg, k21, k13, "
                        "k34")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from controllers.regions import REGION_SAMPLES, phi_grid_deg, region_boundaries

    if not args.step > 0.0:                     # also rejects NaN
        raise ValueError(f"--step={args.step!r} is out of range; allowed: > 0 degrees")
    if args.phi_star_min > args.phi_star_max:
        raise ValueError(f"--phi-star-min={args.phi_star_min:g} must be <= "
                         f"--phi-star-max={args.phi_star_max:g}")
    phi = phi_grid_deg(args.phi_star_min, args.phi_star_max, args.step)
    samples = REGION_SAMPLES if args.samples is None else args.samples
    b = region_boundaries(args.p, phi, n_samples=samples, tol=args.tol)
    keys = ("phi_star_deg", "k21", "k13", "k34")
    if args.json:
        print(json.dumps({key: b[key].tolist() for key in keys}))
        return 0
    print(f"p = {args.p:g} (Δl_2m = Δl_1m / p); boundaries as Δl_1m, capped at 1")
    print(" φ* [deg]      k21      k13      k34")
    for row in zip(*(b[key] for key in keys), strict=True):
        print(f"{row[0]:9.3f}  {row[1]:7.4f}  {row[2]:7.4f}  {row[3]:7.4f}")
    return 0

"""``crawler envelope``: map where a support on f_max really stays fixed."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one number")
    return values


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "envelope", help="sweep T, f_max, f_min and map the slip of the fixed supports",
        description="Run the paper's maneuver in closed loop over a grid of maneuver time T, "
                    "f_max (fixed pads) and f_min (free pads) and write envelope.csv and "
                    "envelope.png: the largest slip of O1 and O4 relative to l^0, with the "
                    "0.5 %% contour. Points with f_min > f_max are skipped.")
    p.add_argument("--times", type=_floats, default=[1, 2, 3, 4, 6, 8], metavar="LIST",
                   help="maneuver times T [s], comma-separated (default 1,2,3,4,6,8)")
    p.add_argument("--f-max", type=_floats, default=[0.15, 0.2, 0.3, 0.45, 0.6, 0.8],
                   metavar="LIST", help="f_max values (default 0.15,0.2,0.3,0.45,0.6,0.8)")
    p.add_argument("--f-min", type=_floats, default=[0.05, 0.1, 0.2], metavar="LIST",
                   help="f_min values (default 0.05,0.1,0.2)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="parallel processes (default: all cores)")
    p.add_argument("--out", type=Path, default=Path("out/envelope"), metavar="DIR",
                   help="output folder, created if missing (default out/envelope)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from crawler_env import envelope

    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    args.out.mkdir(parents=True, exist_ok=True)
    points = envelope.sweep(args.times, args.f_max, args.f_min, workers=args.workers)
    csv = envelope.write_csv(points, args.out / "envelope.csv")
    png = envelope.plot(points, args.out / "envelope.png")
    held = [p for p in points if p.max_slip_fixed_rel <= envelope.SLIP_LIMIT_REL and p.success]
    print(f"crawler envelope: {len(points)} runs, {len(held)} with slip <= 0.5 % of l0 and "
          f"success; wrote {csv} and {png}")
    return 0

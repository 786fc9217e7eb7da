"""``crawler figures``: write the paper's Figs. 9-12 (PNG) and their data (CSV)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "figures", help="reproduce Figs. 9-12 as PNG + CSV",
        description="Write fig9_regions (regions 2, 1, 3, 4 for p = 0.5, 1, 2), fig10_extrema "
                    "(MAX, MIN and the shift of the k21 maximum over p in [0.2, 2]), "
                    "fig11_lengths and fig12_angles (φ* = 30°, p = 1, Δl_1m = 0.6, 0.25, 0.16) "
                    "as .png, with the numbers in .csv files. Needs matplotlib.")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory; created if missing (its parent must exist); "
                        "existing files of the same names are replaced")
    p.add_argument("--phi-step", type=float, default=1.0, metavar="DEG",
                   help="φ* grid step for Figs. 9-10, degrees in (0, 160] (default: 1)")
    p.add_argument("--p-step", type=float, default=0.1, metavar="P",
                   help="step of p over [0.2, 2] for Fig. 10, in (0, 1.8] (default: 0.1)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import math

    from crawler_env.paper_figures import write_all

    if not (math.isfinite(args.p_step) and 0.0 < args.p_step <= 1.8):
        raise ValueError(f"--p-step={args.p_step!r} is out of range; allowed: (0, 1.8]")
    if not (math.isfinite(args.phi_step) and 0.0 < args.phi_step <= 160.0):
        raise ValueError(f"--phi-step={args.phi_step!r} is out of range; allowed: (0, 160]")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} exists and is not a directory")
    if not out.parent.is_dir():
        raise FileNotFoundError(f"--out {str(out)!r}: parent directory {str(out.parent)!r} "
                                "does not exist")
    out.mkdir(exist_ok=True)
    for path in write_all(out, phi_step_deg=args.phi_step, p_step=args.p_step):
        print(path)
    return 0

"""Print timings of the reference-input block (``crawler_env.bench.corrector.corrector_timings``).

Usage: python scripts/bench_corrector.py [--quick]
"""

from __future__ import annotations

import argparse
import math

from crawler_env.bench.corrector import corrector_timings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    print(f"{'case':<18}{'median':>12}{'target':>12}  repeats")
    for name, r in corrector_timings(quick=args.quick).items():
        target = "-" if math.isnan(r["target_s"]) else f"{r['target_s'] * 1e3:.3g} ms"
        print(f"{name:<18}{r['median_s'] * 1e3:>9.3f} ms{target:>12}  {int(r['repeats'])}")


if __name__ == "__main__":
    main()

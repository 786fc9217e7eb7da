"""Run the benchmark suite: ``python scripts/bench.py [--quick] [--out BENCHMARKS.md]``.

A thin entry point for ``crawler bench`` (see ``crawler bench --help``).
"""

import sys

from crawler_env.cli import console

if __name__ == "__main__":
    console(["bench", *sys.argv[1:]])

#!/usr/bin/env python3
"""Endurance soak outside CI: 1,000 cycles of a gait in one episode, reporting failed stages,
the drift off the commanded line (target < 1 % of the distance) and memory growth (target
< 5 %).

Usage: python scripts/soak_crawl.py [CYCLES] [--gait NAME]
"""

import json
import sys

from crawler_env.bench.soak import MAX_CRAWL_CYCLES, crawl_soak
from crawler_env.cli import OneLineParser
from crawler_env.common.budget import add_bounded, announce, parse_args

if __name__ == "__main__":
    parser = OneLineParser(description=__doc__.split("\n\n")[0])
    add_bounded(
        parser,
        "cycles",
        type=int,
        lo=2,
        hi=MAX_CRAWL_CYCLES,
        nargs="?",
        default=1000,
        help="cycles, in {range}: about 9 s of wall time per 100 (default 1000)",
    )
    parser.add_argument(
        "--gait", default="inchworm", help="a gait without a goal (default inchworm)"
    )
    args = parse_args(parser)
    announce(
        "soak_crawl",
        f"{args.cycles:,} cycles of {args.gait}: about {args.cycles * 0.09 / 60:.0f} min",
    )
    result = crawl_soak(
        args.cycles, args.gait, warmup_cycles=min(50, args.cycles // 2), progress=True
    )
    print(json.dumps(result, indent=2))
    ok = (
        result["failed_stages"] == 0
        and result["stopped"] is None
        and result["drift_rel"] < 0.01
        and result["rss_growth_rel"] < 0.05
    )
    sys.exit(0 if ok else 1)

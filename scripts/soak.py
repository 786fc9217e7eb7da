#!/usr/bin/env python3
"""Soak test outside CI: 1,000,000 env steps, reporting memory growth (target < 5 %).

Usage: python scripts/soak.py [STEPS]
"""

import json
import sys

from crawler_env.soak import soak

if __name__ == "__main__":
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    result = soak(steps, progress=True)
    print(json.dumps(result, indent=2))
    sys.exit(0 if result["rss_growth_rel"] < 0.05 else 1)

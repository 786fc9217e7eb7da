#!/usr/bin/env python3
"""Map the slip of the fixed supports over maneuver time, f_max and f_min (same as
``crawler envelope``)."""

import sys

from crawler_env.cli import main

if __name__ == "__main__":
    sys.exit(main(["envelope", *sys.argv[1:]]))

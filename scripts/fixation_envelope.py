#!/usr/bin/env python3
"""Map the slip of the fixed supports over maneuver time, f_max and f_min (same as
``crawler envelope``)."""

import sys

from crawler_env.cli import console

if __name__ == "__main__":
    console(["envelope", *sys.argv[1:]])

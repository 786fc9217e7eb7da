"""``python -m crawler_env.cli``."""

import sys

from crawler_env.cli import main

sys.exit(main())

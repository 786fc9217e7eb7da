"""``python -m crawler_env.cli``."""

from crawler_env.cli import console

console()

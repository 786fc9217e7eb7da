"""Shared fixtures."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from hypothesis import settings

# CI runs the property tests derandomized: the same examples every run, no flaky failures;
# locally they explore new examples each run (and keep failures in .hypothesis/).
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

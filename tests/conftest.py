"""Test-session settings shared by all test files."""

from __future__ import annotations

import os

import matplotlib
from hypothesis import settings

matplotlib.use("Agg")

# CI runs the property tests with a fixed example sequence, so a landing never hinges on a
# random draw; locally they explore new examples each run. Either way a failing example is
# a bug to fix, not to re-roll.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

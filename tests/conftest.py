"""Test-session settings shared by all test files."""

from __future__ import annotations

import os

import matplotlib
import pytest
from hypothesis import settings

matplotlib.use("Agg")

# CI runs the property tests with a fixed example sequence, so a landing never hinges on a
# random draw; locally they explore new examples each run. Either way a failing example is
# a bug to fix, not to re-roll.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Run the files that hold a slow test first, each file's tests in their own order.

    Under pytest-xdist (``make test``: each file on one worker) the longest files then start
    first, so the run does not end with one worker on one long file while the others idle.
    Nothing is dropped or skipped: the order of whole files changes, no more.
    """
    slow_files = {item.path for item in items if item.get_closest_marker("slow") is not None}
    items.sort(key=lambda item: item.path not in slow_files)  # a stable sort

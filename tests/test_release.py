"""What a release carries: the version in one place, a changelog that names every
deprecation with the release that removes it (issue 26)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from antislip import __version__
from antislip._compat import FLAT_MODULES, REMOVED_IN

ROOT = Path(__file__).resolve().parents[1]


def test_the_version_is_written_once() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    attr = project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "antislip._version.__version__"
    text = (ROOT / "src" / "antislip" / "_version.py").read_text()
    assert re.findall(r'^__version__ = "([^"]+)"$', text, re.M) == [__version__]


def test_the_changelog_names_each_deprecation_and_its_removal() -> None:
    text = (ROOT / "CHANGELOG.md").read_text()
    heads = re.findall(r"^## \[([^\]]+)\]", text, re.M)
    assert heads[0] == "Unreleased" and __version__ in heads  # newest first
    unreleased = text.split("## [", 2)[1]
    deprecated = unreleased.split("### Deprecated", 1)[1].split("### ", 1)[0]
    for module in FLAT_MODULES:
        assert f"`antislip.{module}`" in deprecated, module
    assert f"removed in {REMOVED_IN}" in deprecated.replace("**", "")

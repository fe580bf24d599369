"""The flat import paths of the first layout keep working (users' scripts import them).

``tests/golden/flat_names.json`` lists the public names each flat module had at 74874dc,
before the layout redesign. Each must still be importable from the same path, or be one
of the module's ``RETIRED`` names (index constants of the old logs, the old loops), whose
access says what replaced it.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import pytest

OLD_NAMES: dict[str, list[str]] = json.loads(
    (Path(__file__).parent / "golden" / "flat_names.json").read_text()
)


@pytest.mark.parametrize("flat", sorted(OLD_NAMES))
def test_every_old_name_is_still_there_or_says_it_was_retired(flat: str) -> None:
    mod = importlib.import_module(f"antislip.{flat}")
    for name in OLD_NAMES[flat]:
        if name in mod.RETIRED:
            with pytest.raises(AttributeError, match="retired in the layout redesign"):
                getattr(mod, name)
        else:
            assert getattr(mod, name) is not None, f"antislip.{flat}.{name}"
    assert set(mod.RETIRED) <= set(OLD_NAMES[flat])  # nothing retired that never existed
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        mod.nope  # noqa: B018  (the access is the test)


def test_the_paths_the_readme_shows_are_the_new_objects() -> None:
    import antislip
    from antislip.control.dhp_controller import DHPController
    from antislip.learn import run_learning
    from antislip.model.slip import accelerations
    from antislip.plant import constant_torques
    from antislip.slip import accelerations as flat_accelerations

    assert flat_accelerations is accelerations
    assert importlib.import_module("antislip.controller").DHPController is DHPController
    assert run_learning is antislip.run_learning
    assert constant_torques(1.0, 2.0, 3).shape == (3, 2)

"""Scenario keys declared once: a new numeric field reaches every place a key is used.

A record with one more field, declared with :func:`antislip.config.keys.key` in this module
and put in place of ``[learn]``'s record (or of ``[plant]``'s, or of ``[faults]``' declared
with :func:`antislip._validate.declared`), shows up in the resolved ``scenario.toml``, in
``antislip learn --help`` (and its flag sets it), in ``--set`` and in a sweep grid, with its
bounds checked in one line, and nothing else is edited.
"""

from __future__ import annotations

import argparse
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

import pytest

from antislip._validate import declared
from antislip.app import cli
from antislip.app.sweep_command import parse_sets, plan_points
from antislip.config import records
from antislip.config.keys import key, keys_of, sweepable_keys
from antislip.config.loading import load_scenario
from antislip.config.plant_keys import PlantSpec
from antislip.config.records import LearnSpec
from antislip.errors import AntislipInputError
from antislip.experiments.sweep import parse_grid
from antislip.loops.faults import Faults


@dataclass(frozen=True)
class LearnWithWarmup(LearnSpec):
    """``[learn]`` with one more key."""

    warmup: float = key(0.5, kind="float", lo=0.0, lo_open=False, help="warm-up time",
                        unit="s", flag="--warmup")  # fmt: skip


@pytest.fixture
def warmup(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(records.KEYED_TABLES, "learn", LearnWithWarmup)


def _help(command: str) -> str:
    parser = cli.build_parser()
    for action in parser._actions:  # only the test looks inside argparse
        if isinstance(action, argparse._SubParsersAction):
            return " ".join(action.choices[command].format_help().split())
    raise AssertionError("no subcommands")


@pytest.mark.usefixtures("warmup")
def test_a_new_field_is_read_written_flagged_set_and_swept(tmp_path: Path) -> None:
    scn = load_scenario(None, {"kind": "learn"})
    assert isinstance(scn.learn, LearnWithWarmup) and scn.learn.warmup == 0.5
    assert tomllib.loads(scn.to_toml())["learn"]["warmup"] == 0.5  # the resolved scenario.toml

    assert "--warmup WARMUP warm-up time [s] (default 0.5)" in _help("learn")
    args = cli.build_parser().parse_args(["learn", "--warmup", "2"])
    assert cli.scenario_overrides("learn", args) == {"learn.warmup": 2.0}

    set_scn = load_scenario(None, {"kind": "learn", **parse_sets(["learn.warmup=0.7"])})
    assert isinstance(set_scn.learn, LearnWithWarmup) and set_scn.learn.warmup == 0.7
    back = tmp_path / "scenario.toml"
    back.write_text(set_scn.to_toml())
    assert load_scenario(back) == set_scn

    assert "learn.warmup" in sweepable_keys({"learn": records.keyed_record("learn")})
    plan = plan_points(parse_grid(["learn.warmup=0.1,0.2,0.3"]), sets={"learn.steps": 20})
    assert len(plan.points) == 3
    with pytest.raises(
        AntislipInputError, match=r"sweep point 1 .*learn\.warmup = -1: must be a number >= 0"
    ):
        plan_points(parse_grid(["learn.warmup=1,-1"]))


def test_without_the_field_the_key_is_unknown() -> None:
    assert "warmup" not in keys_of(records.keyed_record("learn"))
    with pytest.raises(AntislipInputError, match="unknown key learn.warmup"):
        load_scenario(None, {"kind": "learn", "learn.warmup": 1.0})
    assert "--warmup" not in _help("learn")


@dataclass(frozen=True)
class PlantWithDelay(PlantSpec):
    """``[plant]`` with one more key."""

    delay: float = key(0.0, kind="float", lo=0.0, lo_open=False, help="actuator delay",
                       unit="s", flag="--delay")  # fmt: skip


@dataclass(frozen=True)
class FaultsWithDrift(Faults):
    """``[faults]`` with one more key, declared the way a record below the config layer does."""

    drift: float = declared(0.0, kind="float", lo=0.0, lo_open=False, help="gyro drift")


def test_a_new_plant_or_faults_field_is_read_written_flagged_set_and_swept(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(records.KEYED_TABLES, "plant", PlantWithDelay)
    monkeypatch.setitem(records.KEYED_TABLES, "faults", FaultsWithDrift)
    sets = {"kind": "track", "plant.delay": 0.02, "faults.drift": 0.5}
    scn = load_scenario(None, sets)
    assert isinstance(scn.plant, PlantWithDelay) and scn.plant.delay == 0.02
    assert isinstance(scn.faults, FaultsWithDrift) and scn.faults.drift == 0.5
    written = tomllib.loads(scn.to_toml())
    assert written["plant"]["delay"] == 0.02 and written["faults"]["drift"] == 0.5
    back = tmp_path / "scenario.toml"
    back.write_text(scn.to_toml())
    assert load_scenario(back) == scn

    assert "--delay DELAY actuator delay [s] (default 0)" in _help("track")
    args = cli.build_parser().parse_args(["track", "--delay", "0.01"])
    assert cli.scenario_overrides("track", args) == {"plant.delay": 0.01}
    assert "--delay" not in _help("learn")  # learn takes three of the plant's flags only
    plan = plan_points(parse_grid(["plant.delay=0.01,0.03"]), sets={"kind": "track"}, kind="track")
    assert len(plan.points) == 2
    with pytest.raises(AntislipInputError, match=r"faults\.drift = -1: must be a number >= 0"):
        load_scenario(None, {"kind": "track", "faults.drift": -1})


def test_the_plant_and_faults_keys_are_their_records_fields() -> None:
    assert list(keys_of(PlantSpec)) == [f.name for f in fields(PlantSpec)]
    assert list(keys_of(Faults)) == [f.name for f in fields(Faults)]
    with pytest.raises(AntislipInputError, match="unknown key plant.delay"):
        load_scenario(None, {"kind": "track", "plant.delay": 0.02})

"""The scenario modules by job, the facade ``antislip.app.scenario``, and the TOML writer."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

import antislip.app
from antislip.app import inputs, resolve, scenario, schema, toml_writer, validation
from antislip.app.resolve import load_scenario
from antislip.app.toml_writer import dumps_toml

#: A module of the app layer longer than this does more than one job.
MAX_APP_LINES = 450


def test_app_modules_are_short() -> None:
    folder = Path(antislip.app.__file__).parent
    long = {
        p.name: n
        for p in folder.glob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_APP_LINES
    }
    assert long == {}


def test_the_scenario_module_reexports_the_public_names() -> None:
    homes = (schema, validation, inputs, resolve, toml_writer)
    for name in scenario.__all__:
        obj = getattr(scenario, name)
        assert any(getattr(m, name, None) is obj for m in homes), name
    assert scenario.load_scenario is resolve.load_scenario
    assert scenario.dumps_toml is toml_writer.dumps_toml
    assert scenario.read_scenario_file is inputs.read_scenario_file
    assert scenario.Scenario is schema.Scenario
    assert len(Path(scenario.__file__).read_text().splitlines()) < 100  # a thin facade


def test_writer_leaves_out_none_and_refuses_it_in_arrays() -> None:
    data = {"a": None, "t": {"b": None, "c": (1, 2)}, "u": [{"x": None, "y": 1}]}
    assert tomllib.loads(dumps_toml(data)) == {"t": {"c": [1, 2]}, "u": [{"y": 1}]}
    with pytest.raises(TypeError, match=r"t\.c: TOML cannot write None"):
        dumps_toml({"t": {"c": [1, None]}})


def test_writer_keeps_infinite_floats_infinite() -> None:
    text = dumps_toml({"x": [math.inf, -math.inf], "y": 1e300, "z": -0.0})
    back = tomllib.loads(text)
    assert back["x"] == [math.inf, -math.inf] and back["y"] == 1e300
    assert math.copysign(1.0, back["z"]) == -1.0
    assert "inf" in text and "-inf" in text


def test_infinite_zone_bounds_and_saturation_read_back_the_same(tmp_path: Path) -> None:
    overrides = {
        "kind": "track",
        "road.rectangles": [
            {"x_min": -math.inf, "x_max": 2.0, "y_min": 0.5, "y_max": math.inf, "rho": 0.3}
        ],
        "road.polygons": [{"vertices": [[0, 0], [1, 0], [0, 1]], "rho": 0.5}],
        "controller.pretrain_steps": 0,
    }
    scn = load_scenario(None, overrides)
    assert scn.faults.torque_saturation == math.inf  # the default: no saturation
    path = tmp_path / "s.toml"
    path.write_text(scn.to_toml())
    again = load_scenario(path)
    assert again == scn and again.to_toml() == scn.to_toml()
    zone = again.road.rectangles[0] if again.road is not None else None
    assert zone is not None and zone.x_min == -math.inf and zone.y_max == math.inf


def test_simulate_scenario_omits_the_torques_it_does_not_use(tmp_path: Path) -> None:
    csv = tmp_path / "tau.csv"
    csv.write_text("t,tau_l,tau_r\n0,1,2\n")
    scn = load_scenario(None, {"kind": "simulate", "simulate.torque_csv": str(csv)})
    written = tomllib.loads(scn.to_toml())["simulate"]
    assert "torque" not in written and "torque_steps" not in written
    assert written["torque_csv"] == str(csv.resolve())


def test_validation_errors_are_input_errors() -> None:
    from antislip.errors import AntislipInputError

    err = validation.bad("plant.T", 2.0, "must be a number in (0, 1]")
    assert isinstance(err, AntislipInputError)
    assert str(err) == "plant.T = 2.0: must be a number in (0, 1]"
    with pytest.raises(AntislipInputError, match="NUL"):
        validation.to_path_text("output.folder", "a\x00b")
    with pytest.raises(AntislipInputError, match="output.folder = 'a\\\\x00b'"):
        load_scenario(None, {"kind": "learn", "output.folder": "a\x00b"})

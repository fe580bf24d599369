"""Scenario files: schema, validation, the resolved file, exact re-runs and broken input."""

# The table of bad scenarios reads best one case a line.
# ruff: noqa: E501

from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from antislip.app import cli
from antislip.app.scenario import (
    KINDS,
    Scenario,
    dumps_toml,
    load_scenario,
    parse_assignment,
)
from antislip.app.schema import reproduce_config
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.experiments.reproduce import ReproduceConfig
from antislip.io import read_npz
from antislip.loops.faults import Faults
from antislip.model.params import VehicleParams
from guards import HANG_GUARD

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
#: The console script of the interpreter under test (wherever its environment lives).
ANTISLIP = Path(sys.executable).parent / "antislip"


def _same_npz(a: Path, b: Path) -> None:
    ra, rb = read_npz(a), read_npz(b)
    assert ra.keys() == rb.keys()
    for k in ra:
        nan_ok = ra[k].dtype.kind == "f"
        assert ra[k].dtype == rb[k].dtype and np.array_equal(ra[k], rb[k], equal_nan=nan_ok), k


def _write(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(dumps_toml(data))
    return path


def _main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


# Tiny runs of each kind (fractions of a second).
TINY: dict[str, dict[str, Any]] = {
    "simulate": {"kind": "simulate", "road": {"name": "road2"}, "simulate": {"duration": 0.05}},
    "learn": {"kind": "learn", "learn": {"steps": 20}},
    "track": {
        "kind": "track",
        "path": {"l1": 0.2, "radius": 0.2, "l2": 0.2, "v_ref": 0.5, "ramp_time": 0.5},
        "track": {"extra_time": 0.0},
        "controller": {"name": "fuzzy"},
    },
    "track_dhp": {
        "kind": "track",
        "road": {"name": "road3"},
        "path": {"l1": 0.2, "radius": 0.2, "l2": 0.2, "v_ref": 0.5, "ramp_time": 0.5},
        "track": {"extra_time": 0.0},
        "controller": {"name": "dhp", "pretrain_steps": 20},
    },
}


# --- the record and the resolved file ---------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_resolved_file_reads_back_to_the_same_scenario(kind: str, tmp_path: Path) -> None:
    scn = load_scenario(None, {"kind": kind})
    text = scn.to_toml()
    assert tomllib.loads(text) == scn.to_dict()
    again = load_scenario(_write(tmp_path / "s.toml", tomllib.loads(text)))
    assert again == scn
    assert again.to_toml() == text


def test_defaults_are_filled_in() -> None:
    scn = load_scenario(None, {"kind": "track"})
    assert scn.vehicle == VehicleParams()
    assert (scn.T, scn.substeps, scn.variant, scn.disturbance) == (0.01, 2, "paper", (0.0, 0.0))
    assert scn.controller is not None and scn.controller.dhp == DHPSettings()
    assert scn.controller.pretrain_steps == 10_000
    d = scn.to_dict()
    assert d["road"]["name"] == "road1" and d["output"]["folder"] == "out/track"
    assert set(d) == {"kind", "seed", "output", "vehicle", "plant", "road", "path", "posture"} | {
        "track",
        "controller",
        "faults",
    }
    assert scn.faults == Faults()


def test_toml_writer_round_trips_odd_values() -> None:
    data = {
        "s": 'quote " back \\ tab \t nl \n bell \x07 é 😀',
        "f": [0.1, 1e-300, -2.5e300, math.inf, -math.inf, 1.0, -0.0],
        "i": -(2**62),
        "b": True,
        "t": {"x": [[1.0, 2.0], [3.0, 4.0]], "u": {"y": "z"}},
        "a": [{"p": 1}, {"p": 2}],
        "e": [],
    }
    back = tomllib.loads(dumps_toml(data))
    assert back == data
    assert math.isnan(tomllib.loads(dumps_toml({"n": math.nan}))["n"])


@given(st.text(max_size=30), st.floats(allow_nan=False))
@settings(max_examples=60, deadline=None)
def test_toml_writer_round_trips_any_string_and_float(s: str, x: float) -> None:
    s = s.encode("utf-8", "replace").decode("utf-8")  # TOML strings are valid Unicode
    assert tomllib.loads(dumps_toml({"s": s, "x": x})) == {"s": s, "x": x}


def test_every_example_loads_and_resolves() -> None:
    names = {p.name for p in EXAMPLES.glob("*.toml")}
    assert {
        "sim1_learning.toml",
        "sim2_road1.toml",
        "sim2_road2.toml",
        "sim2_road3.toml",
        "reproduce.toml",
        "light_robot.toml",
        "slippery_patch.toml",
    } <= names
    for name in names:
        scn = load_scenario(EXAMPLES / name)
        assert scn.to_dict() == load_scenario(None, scn.to_dict()).to_dict(), name


def test_reproduce_defaults_are_the_example() -> None:
    """``antislip reproduce`` and examples/reproduce.toml run the same thing."""
    scn = load_scenario(EXAMPLES / "reproduce.toml")
    assert reproduce_config(scn) == ReproduceConfig()
    assert scn.output == cli.resolve_args(cli.build_parser().parse_args(["reproduce"])).output


def test_sim1_example_is_what_antislip_learn_runs() -> None:
    example = load_scenario(EXAMPLES / "sim1_learning.toml")
    plain = cli.resolve_args(cli.build_parser().parse_args(["learn"]))
    assert plain == Scenario(**{**example.__dict__, "output": plain.output})


def test_example_roads_and_vehicle() -> None:
    patch = load_scenario(EXAMPLES / "slippery_patch.toml").plant_config().road
    assert patch(2.0, -0.5) == 0.4 and patch(2.0, 0.5) == 1.0 and patch(8.0, 2.5) == 0.6
    robot = load_scenario(EXAMPLES / "light_robot.toml")
    assert robot.vehicle.m_c == 30.0 and robot.vehicle.m < VehicleParams().m
    sim2 = [load_scenario(EXAMPLES / f"sim2_road{i}.toml") for i in (1, 2, 3)]
    assert [s.plant_config().road.name for s in sim2] == ["road1", "road2", "road3"]


# --- validation ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"kind": "lern"}, "kind = 'lern': allowed: 'simulate'"),
        ({}, "kind is missing"),
        ({"kind": "learn", "vehicle.m_cc": 1.0}, "unknown key vehicle.m_cc (did you mean 'm_c'?)"),
        ({"kind": "learn", "vehicle.m_c": -1.0}, "vehicle.m_c = -1.0 must be > 0"),
        ({"kind": "learn", "vehicle.m_c": "110"}, "vehicle.m_c = '110': must be a finite number"),
        ({"kind": "learn", "vehicle.m_c": True}, "vehicle.m_c = True"),
        ({"kind": "learn", "plant.T": math.nan}, "plant.T = nan: must be a number in (0, 1]"),
        ({"kind": "learn", "plant.T": math.inf}, "plant.T = inf"),
        ({"kind": "learn", "plant.substeps": 2.0}, "plant.substeps = 2.0: must be an integer"),
        ({"kind": "learn", "plant.variant": "papr"}, "did you mean 'paper'?"),
        ({"kind": "learn", "plant.disturbance": [1.0]}, "plant.disturbance = [1.0]"),
        ({"kind": "learn", "plant.disturbance": [-1.0, 0.0]}, "plant.disturbance[0] = -1.0"),
        ({"kind": "learn", "controller.dhp.gamma": 2.0}, "controller.dhp.gamma = 2.0 is outside"),
        ({"kind": "learn", "controller.dhp.model": "nn"}, "controller.dhp.model = 'nn'"),
        ({"kind": "learn", "controller.name": "pi"}, "controller.name = 'pi': allowed: 'dhp'"),
        ({"kind": "learn", "learn.steps": 0}, "learn.steps = 0: must be an integer >= 1"),
        ({"kind": "learn", "learn.steps": 10**9}, "learn.steps = 1000000000"),
        ({"kind": "learn", "path.l1": 1.0}, "[path] is not used by kind = 'learn'"),
        ({"kind": "learn", "vehicle": 3}, "vehicle = 3: must be a table"),
        ({"kind": "track", "road.name": "raod2"}, "did you mean 'road2'?"),
        ({"kind": "track", "road.name": "constant:1.5"}, "road.name = 'constant:1.5'"),
        ({"kind": "track", "road.default": 0.5}, 'road.default = 0.5: only used with road.name = "zones"'),
        ({"kind": "track", "road.rectangles": [{"x_min": 0, "x_max": 1, "y_min": 0, "y_max": 1, "rho": 1.5}]}, "road.rectangles[0].rho = 1.5"),
        ({"kind": "track", "road.rectangles": [{"x_min": 1, "x_max": 0, "y_min": 0, "y_max": 1, "rho": 0.5}]}, "road.rectangles[0] = a table: needs x_min < x_max"),
        ({"kind": "track", "road.rectangles": [{"x_min": 0, "x_max": 1, "y_mn": 0, "y_max": 1, "rho": 0.5}]}, "unknown key road.rectangles[0].y_mn (did you mean 'y_min'?)"),
        ({"kind": "track", "road.polygons": [{"vertices": [[0, 0], [1, 0]], "rho": 0.5}]}, "road.polygons[0].vertices"),
        ({"kind": "track", "path.ramp_time": 1e3}, "path.ramp_time = 1000.0 is too long"),
        ({"kind": "track", "path.ramp_time": 1e6}, "path.ramp_time = 1000000.0 is outside"),
        ({"kind": "track", "posture.lookahead": 0.0}, "posture.lookahead = 0.0 must be > 0"),
        ({"kind": "track", "controller.pi.kp_v": -1.0}, "controller.pi.kp_v = -1.0 must be >= 0"),
        ({"kind": "track", "controller.pi.T": 0.01}, "unknown key controller.pi.T"),
        ({"kind": "track", "controller.weights": "/nonexistent/w.npz"}, "controller.weights = '/nonexistent/w.npz': /nonexistent/w.npz: no such file"),
        ({"kind": "simulate", "simulate.torque": [1.0, 2.0], "simulate.torque_steps": "0:1,1"}, "give only one of"),
        ({"kind": "simulate", "simulate.torque_steps": "1:2,2"}, "simulate.torque_steps = '1:2,2'"),
        ({"kind": "simulate", "simulate.start": [0.0, 0.0]}, "simulate.start = [0.0, 0.0]"),
        ({"kind": "reproduce", "reproduce.variants": ["paper", "icy"]}, "reproduce.variants[1] = 'icy'"),
        ({"kind": "reproduce", "reproduce.variants": []}, "reproduce.variants = []"),
        ({"kind": "reproduce", "controller.name": "dhp"}, "unknown key controller.name"),
    ],
)  # fmt: skip
def test_bad_scenarios_name_the_key(overrides: dict[str, Any], expected: str) -> None:
    with pytest.raises(ValueError) as info:
        load_scenario(None, overrides)
    msg = str(info.value)
    assert expected in msg and "\n" not in msg


def test_weights_of_another_vehicle_or_interval(tmp_path: Path) -> None:
    DHPController(params=VehicleParams(m_c=80.0)).save(tmp_path / "w.npz")
    with pytest.raises(
        ValueError, match=r"controller.weights = .*another vehicle \(differs in m_c"
    ):
        load_scenario(None, {"kind": "learn", "controller.weights": str(tmp_path / "w.npz")})
    DHPController(T=0.02).save(tmp_path / "w2.npz")
    with pytest.raises(ValueError, match="learned with T = 0.02 s"):
        load_scenario(None, {"kind": "learn", "controller.weights": str(tmp_path / "w2.npz")})


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"kind = ", "invalid TOML"),
        (b"\xff\xfe\x00garbage", "not UTF-8"),
        (b'kind = "learn"\n[learn]\nsteps = 5\nsteps = 6\n', "invalid TOML"),
    ],
)
def test_unreadable_files_exit_2(
    content: bytes, expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    code, _, err = _main(["run", str(path)], capsys)
    assert code == 2
    assert err.count("\n") == 1 and str(path) in err and expected in err


def test_missing_file_and_folder_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for path in (tmp_path / "none.toml", tmp_path):
        code, _, err = _main(["run", str(path)], capsys)
        assert code == 2 and err.count("\n") == 1 and "cannot read scenario file" in err


def test_set_syntax() -> None:
    assert parse_assignment("plant.T=0.02") == ("plant.T", 0.02)
    assert parse_assignment("road.name=road2") == ("road.name", "road2")
    assert parse_assignment("reproduce.variants=['paper']") == ("reproduce.variants", ["paper"])
    assert parse_assignment("x.y = true") == ("x.y", True)
    for bad in ("nokey", "=1", "a..b=1", "a b=1"):
        with pytest.raises(ValueError, match="expected KEY.PATH=VALUE"):
            parse_assignment(bad)


# --- runs and exact re-runs -------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TINY))
def test_rerunning_the_resolved_file_is_bit_identical(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = _write(tmp_path / "s.toml", {**TINY[name], "output": {"folder": str(tmp_path / "a")}})
    code, _, err = _main(["run", str(src)], capsys)
    assert code == 0, err
    resolved = tmp_path / "a" / "scenario.toml"
    code, _, err = _main(["run", str(resolved), "--set", f"output.folder={tmp_path / 'b'}"], capsys)
    assert code == 0, err
    _same_npz(tmp_path / "a" / "run.npz", tmp_path / "b" / "run.npz")
    a = tomllib.loads(resolved.read_text())
    b = tomllib.loads((tmp_path / "b" / "scenario.toml").read_text())
    assert a.pop("output") != b.pop("output") and a == b


def test_plain_commands_write_a_scenario_that_reruns_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "tau.csv"
    csv.write_text("t,tau_l,tau_r\n0,2,1\n0.2,-1,3\n")
    runs = {
        "sim": ["simulate", "--road", "road3", "--torque-csv", str(csv), "--duration", "0.5"],
        "dist": ["simulate", "--disturbance", "1,0.5", "--seed", "4", "--duration", "0.3"],
        "lrn": ["learn", "--steps", "150", "--alpha", "0.2", "--model", "rls", "--seed", "2"],
    }
    for tag, argv in runs.items():
        code, _, err = _main([*argv, "--out", str(tmp_path / tag)], capsys)
        assert code == 0, err
        resolved = tmp_path / tag / "scenario.toml"
        again = tmp_path / f"{tag}_again"
        code, _, err = _main(["run", str(resolved), "--set", f"output.folder={again}"], capsys)
        assert code == 0, err
        _same_npz(tmp_path / tag / "run.npz", again / "run.npz")
    assert (tmp_path / "sim" / "torques.csv").read_text() == csv.read_text()
    scn = tomllib.loads((tmp_path / "lrn" / "scenario.toml").read_text())
    assert scn["controller"]["dhp"]["alpha"] == 0.2 and scn["controller"]["dhp"]["model"] == "rls"


def test_learn_from_weights_and_command_csv_is_self_contained(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = _main(["learn", "--steps", "100", "--out", str(tmp_path / "first")], capsys)
    assert code == 0, err
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "cmd.csv").write_text("t,v_d,omega_d\n0,0.5,0\n0.5,0.5,0.3\n")
    os.replace(tmp_path / "first" / "weights.npz", folder / "w.npz")
    src = _write(
        folder / "s.toml",
        {
            "kind": "learn",
            "learn": {"steps": 120, "commands": "cmd.csv"},
            "controller": {"weights": "w.npz"},
            "output": {"folder": str(tmp_path / "a")},
        },
    )
    code, _, err = _main(["run", str(src)], capsys)
    assert code == 0, err
    series = read_npz(tmp_path / "a" / "run.npz")
    assert (
        np.all(series["v_d"] == 0.5) and series["omega_d"][49] == 0 == 0.3 - series["omega_d"][50]
    )
    resolved = tomllib.loads((tmp_path / "a" / "scenario.toml").read_text())
    assert resolved["learn"]["commands"] == "commands.csv"
    assert resolved["controller"]["weights"] == "initial_weights.npz"
    # Move the inputs away: the result folder alone re-runs the run.
    os.replace(folder, tmp_path / "gone")
    code, _, err = _main(
        ["run", str(tmp_path / "a" / "scenario.toml"), "--set", f"output.folder={tmp_path / 'b'}"],
        capsys,
    )
    assert code == 0, err
    _same_npz(tmp_path / "a" / "run.npz", tmp_path / "b" / "run.npz")
    _same_npz(tmp_path / "a" / "weights.npz", tmp_path / "b" / "weights.npz")


def test_scenario_option_with_overriding_flags(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    argv = ["learn", "--scenario", str(EXAMPLES / "sim1_learning.toml"), "--steps", "100"]
    code, _, err = _main([*argv, "--alpha", "0.2", "--gamma", "1", "--out", str(out)], capsys)
    assert code == 0, err
    scn = tomllib.loads((out / "scenario.toml").read_text())
    assert scn["learn"]["steps"] == 100 and scn["controller"]["dhp"]["alpha"] == 0.2
    assert read_npz(out / "run.npz")["v"].shape == (100,)
    # A flag left at its default does not override the file.
    src = _write(tmp_path / "s.toml", {**TINY["simulate"], "plant": {"T": 0.005}})
    code, _, err = _main(["simulate", "--scenario", str(src), "--out", str(tmp_path / "s")], capsys)
    assert code == 0, err
    run = read_npz(tmp_path / "s" / "run.npz")
    assert run["time"][1] == 0.005 and run["rho_l"][0] == 0.6  # road2 from the file
    # --torque given on the command line replaces the file's torque_steps.
    src2 = _write(tmp_path / "s2.toml", {**TINY["simulate"], "simulate": {"torque_steps": "0:1,1"}})
    argv = ["simulate", "--scenario", str(src2), "--torque", "-1,3", "--out", str(tmp_path / "t")]
    code, _, err = _main(argv, capsys)
    assert code == 0, err
    assert read_npz(tmp_path / "t" / "run.npz")["tau_l"][0] == -1.0


def test_scenario_of_another_kind_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _main(["simulate", "--scenario", str(EXAMPLES / "sim1_learning.toml")], capsys)
    assert code == 2 and err.count("\n") == 1 and "kind = 'learn'" in err and "antislip run" in err


def test_console_script_runs_an_example(tmp_path: Path) -> None:
    """The way a user would: the installed script, an example and a short override."""
    proc = subprocess.run(
        [str(ANTISLIP), "run", str(EXAMPLES / "sim1_learning.toml"), "--set", "learn.steps=200"]
        + ["--set", f"output.folder={tmp_path / 'o'}"],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "" and "wrote" in proc.stdout
    assert {"run.npz", "metrics.json", "weights.npz", "scenario.toml"} <= {
        p.name for p in (tmp_path / "o").iterdir()
    }
    bad = subprocess.run(
        [str(ANTISLIP), "run", str(EXAMPLES / "sim2_road2.toml"), "--set", "vehicle.m_c=-3"],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
        check=False,
        cwd=tmp_path,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(
        f"antislip run: error: {EXAMPLES / 'sim2_road2.toml'}: vehicle.m_c = -3.0 must be > 0"
    )


# --- broken files never reach a traceback ------------------------------------------------------
def _leaves(d: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append((*prefix, k))
            out += _leaves(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            if isinstance(v, dict | list):
                out += _leaves(v, (*prefix, i))
    return out


def _full(name: str) -> dict[str, Any]:
    """The resolved tiny scenario: every key present, so mutations can reach all of them."""
    return load_scenario(None, TINY[name]).to_dict()


BAD_VALUES = st.sampled_from(
    [math.nan, math.inf, -math.inf, -1.0, 0.0, 2.0, 1e9, -1, 0, 10**12, True, "x", "", [1.0], {}]
)


@st.composite
def broken_files(draw: st.DrawFn) -> bytes:
    how = draw(st.sampled_from(["typo", "value", "delete", "bytes", "text"]))
    if how == "bytes":
        return draw(st.binary(max_size=200))
    data = copy.deepcopy(_full(draw(st.sampled_from(sorted(TINY)))))
    if how == "text":
        text = dumps_toml(data)
        i = draw(st.integers(0, len(text)))
        return (text[:i] + draw(st.text(max_size=5)) + text[i:]).encode("utf-8", "replace")
    paths = [p for p in _leaves(data) if p[0] != "output"]
    path = draw(st.sampled_from(paths))
    node: Any = data
    for p in path[:-1]:
        node = node[p]
    last = path[-1]
    if how == "typo" and isinstance(last, str):
        k = draw(st.integers(0, len(last) - 1))
        new = last[:k] + draw(st.sampled_from(["", "x", "_", last[k] * 2])) + last[k + 1 :]
        node[new] = node.pop(last)
    elif how == "delete" and isinstance(node, dict):
        del node[last]
    else:
        node[last] = draw(BAD_VALUES)
    return dumps_toml(data).encode()


@pytest.mark.slow
@given(broken_files())
@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
def test_broken_files_end_in_one_line(content: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_bytes(content)
        import contextlib
        import io

        err = io.StringIO()
        cwd = os.getcwd()
        os.chdir(tmp)  # a valid output.folder lands in the temporary folder
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                try:
                    code = cli.main(["run", str(path), "--set", f"output.folder={tmp}/out"])
                except SystemExit as exc:
                    code = int(exc.code or 0)
        finally:
            os.chdir(cwd)
        text = err.getvalue()
        assert "Traceback" not in text
        if code == 2:
            assert text.count("\n") == 1 and text.startswith("antislip run: "), text
        elif code == 3:
            # A run that diverged: progress lines may come first, the last line says so.
            last = text.strip().splitlines()[-1]
            assert last.startswith("antislip run: ") and "diverged" in last, text
        else:
            assert code == 0, text


def test_faults_table_runs_and_reruns_bit_for_bit(tmp_path: Path) -> None:
    text = """
kind = "track"
[road]
name = "road2"
[controller]
name = "pi"
[track]
extra_time = 0.0
[faults]
noise_v = 0.01
noise_seed = 4
weak_wheel = "left"
weak_factor = 0.8
torque_saturation = 20.0
grip_loss_wheel = "right"
grip_loss_time = 3.0
"""
    src = tmp_path / "f.toml"
    src.write_text(text)
    a = tmp_path / "a"
    assert cli.main(["run", str(src), "--set", f"output.folder={str(a)!r}"]) == 0
    scn = load_scenario(a / "scenario.toml")
    assert scn.faults.grip_loss_wheel == "right" and scn.faults.torque_saturation == 20.0
    b = tmp_path / "b"
    assert cli.main(["run", str(a / "scenario.toml"), "--set", f"output.folder={str(b)!r}"]) == 0
    _same_npz(a / "run.npz", b / "run.npz")
    run = read_npz(a / "run.npz")
    late = run["time"] >= 3.0
    assert np.all(run["rho_r"][late] == 0.2) and np.all(run["rho_r"][~late] == 1.0)
    assert np.max(np.abs(run["tau_l"])) <= 20.0 * 0.8 + 1e-12


@pytest.mark.parametrize(
    ("line", "needle"),
    [
        ("weak_factor = 0.0", "faults.weak_factor = 0.0"),
        ("weak_wheel = 'front'", "faults.weak_wheel = 'front'"),
        ("torque_saturation = -1.0", "faults.torque_saturation = -1.0"),
        ("noise_v = nan", "faults.noise_v = nan"),
        ("grip_los_time = 1.0", "did you mean 'grip_loss_time'"),
    ],
)
def test_bad_faults_table_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], line: str, needle: str
) -> None:
    src = tmp_path / "f.toml"
    src.write_text(f'kind = "learn"\n[learn]\nsteps = 10\n[faults]\n{line}\n')
    assert cli.main(["run", str(src)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_montecarlo_writes_and_reruns_its_scenario(tmp_path: Path) -> None:
    a = tmp_path / "a"
    argv = ["montecarlo", "--runs", "3", "--steps", "300", "--quiet", "--out", str(a)]
    assert cli.main(argv) == 0
    scn = load_scenario(a / "scenario.toml")
    assert scn.kind == "montecarlo" and scn.montecarlo is not None
    assert (scn.montecarlo.runs, scn.montecarlo.steps) == (3, 300)
    b = tmp_path / "b"
    assert cli.main(["run", str(a / "scenario.toml"), "--set", f"output.folder={str(b)!r}"]) == 0
    assert (a / "runs.csv").read_bytes() == (b / "runs.csv").read_bytes()


def test_montecarlo_scenario_with_flag_overrides(tmp_path: Path) -> None:
    out = tmp_path / "o"
    argv = ["montecarlo", "--scenario", str(EXAMPLES / "montecarlo_random_roads.toml")]
    argv += ["--runs", "1", "--controllers", "fuzzy", "--variants", "paper", "--quiet"]
    assert cli.main([*argv, "--out", str(out)]) == 0
    scn = load_scenario(out / "scenario.toml")
    assert scn.montecarlo is not None and scn.montecarlo.study == "sim2"
    assert scn.montecarlo.controllers == ("fuzzy",) and scn.montecarlo.runs == 1


@pytest.mark.parametrize(
    ("sets", "needle"),
    [
        (["montecarlo.study=sim9"], "montecarlo.study = 'sim9'"),
        (["montecarlo.rho_range=[0.0, 1.0]"], "montecarlo.rho_range"),
        (["montecarlo.controllers=['lqr']"], "montecarlo.controllers"),
        (["montecarlo.run=3"], "did you mean 'runs'"),
    ],
)
def test_bad_montecarlo_scenario_is_one_line(
    capsys: pytest.CaptureFixture[str], sets: list[str], needle: str
) -> None:
    argv = ["run", str(EXAMPLES / "montecarlo_random_roads.toml")]
    for s in sets:
        argv += ["--set", s]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err

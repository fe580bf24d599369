"""The robot log format: what the reader takes, and bad logs ending in one line and exit 2."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from antislip.app.cli import main
from antislip.errors import AntislipInputError
from antislip.experiments.robot_log import RobotLog, read_log_csv

HEADER = "t,tau_l,tau_r,wheel_l,wheel_r,v,omega"


def _rows(n: int = 12, dt: float = 0.01) -> list[str]:
    return [
        f"{k * dt:.3f},1.0,1.5,{k * 0.1:.3f},{k * 0.12:.3f},{k * 0.01:.3f},0.0" for k in range(n)
    ]


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "log.csv"
    p.write_text(text)
    return p


def _identify(path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> str:
    code = main(["identify", str(path), "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err
    assert code == 2
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_reads_columns_in_any_order_with_dropouts_and_held_torques(tmp_path: Path) -> None:
    rows = _rows()
    rows[3] = "0.030,,1.5,,0.36,0.03,0.0"  # torque held, left encoder dropped out
    head = "omega,t,tau_l,tau_r,wheel_l,wheel_r,v"
    body = []
    for r in rows:
        c = r.split(",")
        body.append(",".join([c[6], *c[:6]]))
    log = read_log_csv(_write(tmp_path, "\n".join([head, *body]) + "\n"))
    assert len(log) == 12
    assert log.tau_l[3] == 1.0
    assert math.isnan(log.wheel_l[3])
    np.testing.assert_allclose(log.v, np.arange(12) * 0.01)


def test_uneven_sampling_and_a_gap_split_the_log_into_pieces(tmp_path: Path) -> None:
    times = [0.0, 0.01, 0.025, 0.03, 0.04, 0.05, 0.5, 0.51, 0.52, 0.535, 0.54, 0.55]
    rows = [f"{t},0,0,0,0,0,0" for t in times]
    log = read_log_csv(_write(tmp_path, "\n".join([HEADER, *rows])))
    assert log.gaps().tolist() == [5]
    assert log.pieces() == [(0, 6), (6, 12)]


def test_currents_become_torques_with_the_torque_constant(tmp_path: Path) -> None:
    head = "t,i_l,i_r,wheel_l,wheel_r,v,omega"
    rows = [f"{k * 0.01},{k},{2 * k},0,0,0,0" for k in range(12)]
    p = _write(tmp_path, "\n".join([head, *rows]))
    log = read_log_csv(p, torque_constant=0.5)
    np.testing.assert_allclose(log.tau_r, np.arange(12) * 1.0)
    with pytest.raises(AntislipInputError, match="torque constant"):
        read_log_csv(p)


def test_to_csv_reads_back_the_same_record(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    n = 20
    arrays = {k: rng.normal(size=n) for k in ("tau_l", "tau_r", "wheel_l", "wheel_r", "v", "omega")}
    arrays["v"][4] = np.nan
    log = RobotLog(
        t=np.cumsum(rng.uniform(0.005, 0.02, n)), surface=("a",) * 10 + ("b",) * 10, **arrays
    )
    back = read_log_csv(_write(tmp_path, log.to_csv()))
    for k in ("t", *arrays):
        np.testing.assert_array_equal(getattr(back, k), getattr(log, k))
    assert back.surface == log.surface


def _with(k: int, row: str) -> str:
    """The good log with its data row k replaced by ``row`` (line k + 2 of the file)."""
    rows = _rows()
    rows[k] = row
    return HEADER + "\n" + "\n".join(rows)


NO_OMEGA = "t,tau_l,tau_r,wheel_l,wheel_r,v\n" + "\n".join(r.rsplit(",", 1)[0] for r in _rows())
BAD_LOGS = {
    "missing": (NO_OMEGA, "no column 'omega'"),
    "unknown": (HEADER.replace("omega", "omgea") + "\n" + "\n".join(_rows()), "column 'omgea'"),
    "t-back": (_with(5, "0.020,1,1,0,0,0,0"), "line 7, column t"),
    "nan-text": (_with(4, "0.040,1,1,nan,0,0,0"), "line 6, column wheel_l"),
    "word": (_with(4, "0.040,1,1,0,fast,0,0"), "line 6, column wheel_r"),
    "short-row": (_with(4, "0.040,1,1,0,0,0"), "line 6: 6 values"),
    "first-torque": (_with(0, "0.0,,1,0,0,0,0"), "line 2, column tau_l: empty"),
    "no-t": (_with(4, ",1,1,0,0,0,0"), "line 6, column t: empty"),
    "few-rows": (HEADER + "\n" + "\n".join(_rows()[:3]), "3 rows"),
    "huge-torque": (_with(4, "0.040,1e9,1,0,0,0,0"), "tau_l = 1e+09"),
    "empty": ("", "empty file"),
}


@pytest.mark.parametrize(("text", "expected"), BAD_LOGS.values(), ids=BAD_LOGS.keys())
def test_a_bad_log_ends_in_one_line_and_exit_2(
    text: str, expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    line = _identify(_write(tmp_path, text), tmp_path, capsys)
    assert expected in line
    assert not (tmp_path / "out" / "identified.json").exists()


def test_replay_without_commands_refuses_a_controller(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "robot.toml"
    scenario.write_text('kind = "simulate"\n[plant]\nvariant = "tyre"\n')
    log = _write(tmp_path, "\n".join([HEADER, *_rows(40)]))
    code = main(["replay", str(log), "--scenario", str(scenario), "--controller", "pi",
                 "--out", str(tmp_path / "rep")])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "no columns v_d, omega_d" in err[0]


def test_identify_refuses_a_variant_without_surfaces(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = _write(tmp_path, "\n".join([HEADER, *_rows(40)]))
    assert "--variant 'paper'" in _identify(log, tmp_path, capsys, "--variant", "paper")
    assert "overlaps" in _identify(log, tmp_path, capsys, "--segments", "0:0.2,0.1:0.3")

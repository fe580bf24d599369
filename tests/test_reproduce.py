"""The paper reproduction in a bounded form: files complete and consistent, verdicts computed."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from antislip.app.cli import main
from antislip.control.dhp_controller import DHPController
from antislip.experiments import reproduce as rep
from antislip.io import read_npz
from antislip.model.params import VehicleParams

PAPER_ROAD2 = [(0.6, 1.0), (0.6, 0.6), (1.0, 1.0), (0.6, 0.6), (1.0, 1.0)]
PAPER_ROAD3 = [(1.0, 0.6), (1.0, 1.0), (0.6, 0.6), (1.0, 1.0), (0.6, 0.6)]


@pytest.fixture(scope="module")
def bounded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("report")
    metrics = rep.reproduce(out, rep.ReproduceConfig(sim1_steps=1500), progress=lambda _: None)
    return out, metrics


def test_report_files_are_complete(bounded: tuple[Path, dict[str, Any]]) -> None:
    out, metrics = bounded
    names = {p.name for p in out.iterdir()}
    assert {"metrics.json", "REPORT.md", "sim1", "sim1_tracking.png", "sim1_weights.png"} <= names
    assert not (out / ".incomplete").exists()
    for variant in rep.VARIANTS:
        for fig in (
            f"fig6_trajectories_fuzzy_{variant}.png",
            f"fig7_trajectories_dhp_{variant}.png",
            f"fig8_omega_road2_fuzzy_{variant}.png",
            f"fig9_omega_road2_dhp_{variant}.png",
            f"fig10_v_road2_dhp_{variant}.png",
            f"fuzzy_v_road2_fuzzy_{variant}.png",
            f"pi_trajectories_pi_{variant}.png",
        ):
            assert (out / fig).stat().st_size > 1000, fig
    assert {"weights.npz", "run.npz", "metrics.json"} <= {p.name for p in (out / "sim1").iterdir()}
    assert json.loads((out / "metrics.json").read_text()) == metrics


def test_metrics_cover_every_variant_controller_and_road(
    bounded: tuple[Path, dict[str, Any]],
) -> None:
    _, metrics = bounded
    assert metrics["simulation1"]["steps"] == 1500
    for variant in rep.VARIANTS:
        for ctrl in rep.CONTROLLERS:
            m = metrics["simulation2"][variant][ctrl]
            assert set(m["roads"]) == set(rep.ROADS)
            pairs = m["pairs"].values()
            assert m["max_distance_hausdorff"] == max(p["hausdorff"] for p in pairs)
            assert m["max_distance_time_aligned"] == max(p["time_aligned"] for p in pairs)
            # The Hausdorff distance never exceeds the time-aligned one for equal-length runs.
            for p in pairs:
                assert p["hausdorff"] <= p["time_aligned"] + 1e-12
            for road, segs in (("road2", PAPER_ROAD2), ("road3", PAPER_ROAD3)):
                got = [(s["rho_l"], s["rho_r"]) for s in m["segments"][road]]
                assert got == segs, (variant, ctrl, road, got)
            s3 = metrics["simulation3"][variant][ctrl]["road2_segments"]
            assert s3 == m["segments"]["road2"]
            for s in s3:
                assert s["t_end"] > s["t_start"]
                assert s["rms_v_error"] is not None and s["rms_v_error"] >= 0


def test_report_rows_are_the_computed_verdicts(bounded: tuple[Path, dict[str, Any]]) -> None:
    out, metrics = bounded
    rows = rep.verdicts(metrics)
    # One Simulation-1 row and three rows per variant.
    assert len(rows) == 1 + 3 * len(rep.VARIANTS)
    text = (out / "REPORT.md").read_text()
    assert text == rep.render_report(metrics)
    for r in rows:
        assert f"**{r['verdict']}**" in text
        assert r["verdict"] in ("reproduced", "not reproduced")


def test_verdicts_follow_the_metrics_not_the_text(bounded: tuple[Path, dict[str, Any]]) -> None:
    _, metrics = bounded
    m = copy.deepcopy(metrics)
    d = m["simulation2"]["paper"]
    d["fuzzy"]["max_distance_hausdorff"] = 1.08
    d["dhp"]["max_distance_hausdorff"] = 0.23
    row = next(
        r for r in rep.verdicts(m) if r["variant"] == "paper" and "max distance" in r["claim"]
    )
    assert row["verdict"] == "reproduced"
    d["dhp"]["max_distance_hausdorff"] = 0.9
    row = next(
        r for r in rep.verdicts(m) if r["variant"] == "paper" and "max distance" in r["claim"]
    )
    assert row["verdict"] == "not reproduced"
    m["simulation1"]["weights_settled_step"] = None
    assert rep.verdicts(m)[0]["verdict"] == "not reproduced"


def test_an_interrupted_run_leaves_nothing_that_looks_complete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def boom(*args: object, **kwargs: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(rep, "_figures", boom)
    with pytest.raises(RuntimeError):
        rep.reproduce(
            tmp_path,
            rep.ReproduceConfig(sim1_steps=200, variants=("paper",)),
            progress=lambda _: None,
        )
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_folder_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    code = main(["reproduce", "--out", str(blocker / "report"), "--sim1-steps", "100"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "cannot be written" in err[0]


def test_weights_of_another_vehicle_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "w.npz"
    DHPController(params=VehicleParams(m_c=80.0), seed=3).save(path)
    code = main(["reproduce", "--out", str(tmp_path / "r"), "--weights", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "another vehicle" in err[0] and "m_c" in err[0]
    assert not (tmp_path / "r" / "metrics.json").exists()


def test_unknown_variant_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["reproduce", "--out", str(tmp_path), "--variants", "paper,icy"])
    assert code == 2
    assert "icy" in capsys.readouterr().err


def test_reproduction_is_deterministic(tmp_path: Path) -> None:
    cfg = rep.ReproduceConfig(sim1_steps=500, variants=("traction",))
    a = rep.reproduce(tmp_path / "a", cfg, progress=lambda _: None)
    b = rep.reproduce(tmp_path / "b", cfg, progress=lambda _: None)
    assert a == b
    ra = read_npz(tmp_path / "a" / "sim1" / "run.npz")
    rb = read_npz(tmp_path / "b" / "sim1" / "run.npz")
    assert ra.keys() == rb.keys()
    for k in ra:
        assert np.array_equal(ra[k], rb[k], equal_nan=True), k


def test_die_out_claim_needs_an_error_that_dies_out(bounded: tuple[Path, dict[str, Any]]) -> None:
    _, metrics = bounded
    m = copy.deepcopy(metrics)
    segs = m["simulation3"]["paper"]["dhp"]["road2_segments"]

    def verdict() -> str:
        rows = rep.verdicts(m)
        return next(r for r in rows if r["variant"] == "paper" and "die out" in r["claim"])[
            "verdict"
        ]

    for s in segs[1:]:
        s["peak_abs_v_error_start"] = 0.01
        s["recovery_steps_after_start_peak"] = 0
    assert verdict() == "not reproduced"  # nothing appeared that could die out
    segs[2]["peak_abs_v_error_start"] = 0.3
    segs[2]["recovery_steps_after_start_peak"] = 120
    assert verdict() == "reproduced"
    segs[2]["recovery_steps_after_start_peak"] = None
    assert verdict() == "not reproduced"


def test_report_tables_keep_their_columns(bounded: tuple[Path, dict[str, Any]]) -> None:
    import re

    out, _ = bounded
    for line in (out / "REPORT.md").read_text().splitlines():
        if line.startswith("| Sim"):
            # Six cells: seven bars that are not escaped.
            assert len(re.findall(r"(?<!\\)\|", line)) == 7, line

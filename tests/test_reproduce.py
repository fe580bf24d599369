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
from antislip.writers import reproduction as rfiles

PAPER_ROAD2 = [(0.6, 1.0), (0.6, 0.6), (1.0, 1.0), (0.6, 0.6), (1.0, 1.0)]
PAPER_ROAD3 = [(1.0, 0.6), (1.0, 1.0), (0.6, 0.6), (1.0, 1.0), (0.6, 0.6)]


@pytest.fixture(scope="module")
def bounded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("report")
    metrics = rfiles.reproduce(out, rep.ReproduceConfig(sim1_steps=1500), progress=lambda _: None)
    return out, metrics


def test_report_files_are_complete(bounded: tuple[Path, dict[str, Any]]) -> None:
    out, metrics = bounded
    names = {p.name for p in out.iterdir()}
    assert {"metrics.json", "REPORT.md", "sim1", "sim1_tracking.png", "sim1_weights.png"} <= names
    assert rfiles.MANIFEST in names
    assert not (out / ".incomplete").exists()
    for variant in rep.PAPER_VARIANTS:
        for fig in (
            f"fig6_trajectories_fuzzy_{variant}.png",
            f"fig7_trajectories_dhp_{variant}.png",
            f"fig8_omega_road2_fuzzy_{variant}.png",
            f"fig9_omega_road2_dhp_{variant}.png",
            f"fig10_v_road2_dhp_{variant}.png",
            f"fuzzy_v_road2_fuzzy_{variant}.png",
            f"pi_trajectories_pi_{variant}.png",
            f"deviation_from_road1_fuzzy_{variant}.png",
            f"deviation_from_road1_dhp_{variant}.png",
            f"deviation_from_road1_pi_{variant}.png",
        ):
            assert (out / fig).stat().st_size > 1000, fig
    assert {"weights.npz", "run.npz", "metrics.json"} <= {p.name for p in (out / "sim1").iterdir()}
    assert json.loads((out / "metrics.json").read_text()) == metrics


def test_metrics_cover_every_variant_controller_and_road(
    bounded: tuple[Path, dict[str, Any]],
) -> None:
    _, metrics = bounded
    assert metrics["simulation1"]["steps"] == 1500
    for variant in rep.PAPER_VARIANTS:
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
    assert len(rows) == 1 + 3 * len(rep.PAPER_VARIANTS)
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
    d["fuzzy"]["max_distance_from_road1_hausdorff"] = 0.6
    d["dhp"]["max_distance_from_road1_hausdorff"] = 0.12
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

    monkeypatch.setattr(rfiles, "write_figures", boom)  # the disk fills up writing figures
    with pytest.raises(RuntimeError):
        rfiles.reproduce(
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


@pytest.mark.slow
def test_reproduction_is_deterministic(tmp_path: Path) -> None:
    cfg = rep.ReproduceConfig(sim1_steps=500, variants=("traction",))
    a = rfiles.reproduce(tmp_path / "a", cfg, progress=lambda _: None)
    b = rfiles.reproduce(tmp_path / "b", cfg, progress=lambda _: None)
    assert a == b
    ra = read_npz(tmp_path / "a" / "sim1" / "run.npz")
    rb = read_npz(tmp_path / "b" / "sim1" / "run.npz")
    assert ra.keys() == rb.keys()
    for k in ra:
        assert np.array_equal(ra[k], rb[k], equal_nan=True), k


def test_die_out_claim_needs_an_error_that_dies_out(bounded: tuple[Path, dict[str, Any]]) -> None:
    _, metrics = bounded
    m = copy.deepcopy(metrics)
    segs = m["simulation3"]["paper"]["dhp"]["road2_segments_minus_road1"]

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


def test_metrics_hold_the_bounded_path_distances(bounded: tuple[Path, dict[str, Any]]) -> None:
    out, metrics = bounded
    xe, ye = 9.0, 11.0  # the end of the default path (4 m, radius 5 m, 6 m)
    for variant in rep.PAPER_VARIANTS:
        for ctrl in rep.CONTROLLERS:
            m = metrics["simulation2"][variant][ctrl]
            for s in m["roads"].values():
                fx, fy = s["final_position"]
                assert s["end_error"] == pytest.approx(np.hypot(fx - xe, fy - ye), abs=1e-12)
                # The path lies on its extension: the bounded distance is never smaller.
                assert s["max_distance_to_path"] >= s["max_path_deviation"] - 1e-12
                assert s["max_distance_to_path"] >= s["end_error"] - 1e-12
            from1 = [p for k, p in m["pairs"].items() if k.startswith("road1-")]
            assert m["max_distance_from_road1_hausdorff"] == max(p["hausdorff"] for p in from1)
            slip = metrics["simulation3"][variant][ctrl]["road2_segments_minus_road1"]
            assert [(s["rho_l"], s["rho_r"]) for s in slip] == PAPER_ROAD2
    report = (out / "REPORT.md").read_text()
    assert "| end error [m] |" in report and "max distance to path [m]" in report


# --- verdicts from synthetic numbers ---------------------------------------------------------


def _seg(peak: float = 0.0, rec: int | None = 0, resid: float = 0.0, adapt: int | None = 0) -> dict:
    return {
        "rho_l": 0.6, "rho_r": 1.0, "t_start": 0.0, "t_end": 5.0, "rms_v_error": 0.0,
        "rms_omega_error": 0.0, "mean_abs_omega_error_second_half": resid,
        "adaptation_steps": adapt, "peak_abs_v_error_start": peak,
        "recovery_steps_after_start_peak": rec,
    }  # fmt: skip


def _synthetic(
    all_pairs: tuple[float, float] = (1.08, 0.23),
    from_road1: tuple[float, float] = (0.6, 0.1),
    road2: dict[str, list[dict]] | None = None,
    slip: dict[str, list[dict]] | None = None,
) -> dict[str, Any]:
    """A metrics.json with one variant, fuzzy and DHP: only the numbers a verdict reads."""
    s2 = {
        name: {
            "max_distance_hausdorff": all_pairs[i],
            "max_distance_time_aligned": all_pairs[i],
            "max_distance_from_road1_hausdorff": from_road1[i],
        }  # fmt: skip
        for i, name in enumerate(("fuzzy", "dhp"))
    }
    plain = [_seg() for _ in range(5)]
    road2 = road2 or {"fuzzy": plain, "dhp": plain}
    slip = slip or {"fuzzy": plain, "dhp": plain}
    s3 = {n: {"road2_segments": road2[n], "road2_segments_minus_road1": slip[n]} for n in s2}
    return {"simulation1": None, "simulation2": {"v": s2}, "simulation3": {"v": s3}}


def _verdict(metrics: dict[str, Any], claim: str) -> dict[str, str]:
    return next(r for r in rep.verdicts(metrics) if claim in r["claim"])


@pytest.mark.parametrize(
    ("settled", "ok", "words", "not_words"),
    [
        (930, True, "settled at step 930, earlier than the paper's 3000", "later"),
        (3000, True, "settled at step 3000, as in the paper", "earlier"),
        (3500, True, "later than the paper's 3000 but within the limit of step 4000", "earlier"),
        (4500, False, "settled at step 4500, after the limit of step 4000", "earlier"),
        (None, False, "never settled", "earlier"),
    ],
)
def test_sim1_verdict_says_when_the_weights_settled(
    settled: int | None, ok: bool, words: str, not_words: str
) -> None:
    s1 = {
        "success": True, "status": "ok", "rms_v_error": 0.01, "rms_omega_error": 0.01,
        "rms_v_error_first_1000": 1.0, "rms_omega_error_first_1000": 1.0,
        "weights_settled_step": settled,
    }  # fmt: skip
    m = _synthetic()
    m["simulation1"] = s1
    row = rep.verdicts(m)[0]
    assert row["verdict"] == ("reproduced" if ok else "not reproduced")
    assert words in row["why"] and not_words not in row["why"]
    assert "settled by step" not in row["why"]


@pytest.mark.parametrize(
    ("all_pairs", "from_road1", "ok", "words"),
    [
        ((1.08, 0.23), (0.6, 0.1), True, "smaller than fuzzy's"),
        ((1.08, 0.23), (0.6, 0.4), False, "from road 1"),  # slip's part not reduced enough
        ((1.08, 0.6), (0.6, 0.1), False, "all pairs"),  # the paper's measure not reduced
        ((0.004, 0.0), (0.002, 0.0), False, "no large distance"),  # nothing to reduce
        ((0.0, 0.0), (0.0, 0.0), False, "no large distance"),
    ],
)
def test_sim2_verdict_flips_with_the_distances(
    all_pairs: tuple[float, float], from_road1: tuple[float, float], ok: bool, words: str
) -> None:
    row = _verdict(_synthetic(all_pairs, from_road1), "max distance")
    assert row["verdict"] == ("reproduced" if ok else "not reproduced")
    assert words in row["why"]


@pytest.mark.parametrize(
    ("fuzzy", "dhp", "adapt", "ok"),
    [
        (0.2, 0.05, 80, True),
        (0.2, 0.15, 80, False),
        (0.2, 0.05, None, False),
        (0.01, 0.0, 0, False),
    ],
)
def test_sim3_residual_verdict_uses_the_slip_part(
    fuzzy: float, dhp: float, adapt: int | None, ok: bool
) -> None:
    # Road 2 alone shows fuzzy's large residual in every case: only the slip part decides.
    big = {"fuzzy": [_seg(resid=0.5)] * 5, "dhp": [_seg(resid=0.01)] * 5}
    slip = {"fuzzy": [_seg(resid=fuzzy)] * 5, "dhp": [_seg(resid=dhp, adapt=adapt)] * 5}
    row = _verdict(_synthetic(road2=big, slip=slip), "segment 1")
    assert row["verdict"] == ("reproduced" if ok else "not reproduced")


def test_die_out_verdict_ignores_peaks_road_1_shows_as_well() -> None:
    # Large start peaks on road 2 that road 1 shows just as large: their slip part is 0.
    raw = {"fuzzy": [_seg()] * 5, "dhp": [_seg(peak=0.4, rec=10)] * 5}
    none = {"fuzzy": [_seg()] * 5, "dhp": [_seg(peak=0.0, rec=0)] * 5}
    row = _verdict(_synthetic(road2=raw, slip=none), "die out")
    assert row["verdict"] == "not reproduced" and "no large error" in row["why"]
    some = {
        "fuzzy": none["fuzzy"],
        "dhp": [_seg(), _seg(0.2, 150), _seg(), _seg(0.01, None), _seg()],
    }
    assert _verdict(_synthetic(road2=raw, slip=some), "die out")["verdict"] == "reproduced"
    some["dhp"][1] = _seg(0.2, 250)
    row = _verdict(_synthetic(road2=raw, slip=some), "die out")
    assert row["verdict"] == "not reproduced" and "segment 2" in row["why"]


# --- the output folder: only the previous run's own files are removed -----------------------

FUZZY_ONLY = rep.ReproduceConfig(variants=("paper",), controllers=("fuzzy",))


@pytest.mark.slow
def test_a_rerun_removes_only_files_the_last_run_recorded(tmp_path: Path) -> None:
    quiet = lambda _: None  # noqa: E731
    rfiles.reproduce(tmp_path, rep.ReproduceConfig(sim1_steps=200, variants=("paper",)), quiet)
    assert (tmp_path / "sim1" / "run.npz").exists()
    assert (tmp_path / "fig7_trajectories_dhp_paper.png").exists()
    (tmp_path / "sim1" / "my_notes.txt").write_text("mine")
    (tmp_path / "fig_mine.png").write_bytes(b"mine")
    (tmp_path / "pi_mine.png").write_bytes(b"mine")
    (tmp_path / "mine").mkdir()
    rfiles.reproduce(tmp_path, FUZZY_ONLY, quiet)
    # The user's files and folders survive, whatever their names look like.
    assert (tmp_path / "sim1" / "my_notes.txt").read_text() == "mine"
    assert (tmp_path / "fig_mine.png").read_bytes() == b"mine"
    assert (tmp_path / "pi_mine.png").read_bytes() == b"mine"
    assert (tmp_path / "mine").is_dir()
    # The first run's files the second does not write are gone; its own are there.
    assert sorted(p.name for p in (tmp_path / "sim1").iterdir()) == ["my_notes.txt"]
    for gone in ("sim1_tracking.png", "fig7_trajectories_dhp_paper.png", "pi_v_road2_pi_paper.png"):
        assert not (tmp_path / gone).exists(), gone
    manifest = json.loads((tmp_path / rfiles.MANIFEST).read_text())
    users = ("my_notes.txt", "fig_mine.png", "pi_mine.png", rfiles.MANIFEST)
    assert set(manifest["files"]) == {
        str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")
        if p.is_file() and p.name not in users
    }  # fmt: skip
    assert (tmp_path / "fig6_trajectories_fuzzy_paper.png").exists()
    # sim1/ was made by the first run; it stays, recorded, while the user's file is in it.
    assert manifest["folders"] == ["sim1"]
    (tmp_path / "sim1" / "my_notes.txt").unlink()
    rfiles.reproduce(tmp_path, FUZZY_ONLY, quiet)
    assert not (tmp_path / "sim1").exists()
    assert json.loads((tmp_path / rfiles.MANIFEST).read_text())["folders"] == []


def test_a_hostile_manifest_removes_nothing_outside_the_folder(tmp_path: Path) -> None:
    out = tmp_path / "out"
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "victim.txt"
    victim.write_text("keep")
    out.mkdir()
    (out / "link").symlink_to(outside, target_is_directory=True)
    (out / "evil.png").symlink_to(victim)
    names = [
        "../outside/victim.txt", str(victim), "link/victim.txt", "sub/../../outside/victim.txt",
        "./../outside/victim.txt", "evil.png", "", ".", "..", "link", "a\\..\\..\\x", 7, None,
        "../outside", "/", "//" + str(victim),
    ]  # fmt: skip
    (out / rfiles.MANIFEST).write_text(
        json.dumps({"format": rfiles.MANIFEST_FORMAT, "files": names, "folders": names})
    )
    rfiles.reproduce(out, FUZZY_ONLY, lambda _: None)
    assert victim.read_text() == "keep"
    assert (out / "link").is_symlink() and (out / "evil.png").is_symlink()
    assert sorted(p.name for p in outside.iterdir()) == ["victim.txt"]
    assert (out / "metrics.json").exists()


@pytest.mark.parametrize(
    "rel", ["../x", "/etc/passwd", "a/../b", "./a", "a//b", "", "a\\b", "a\x00b", "link/x", 3]
)
def test_manifest_entries_outside_the_folder_are_refused(tmp_path: Path, rel: object) -> None:
    (tmp_path / "link").symlink_to(tmp_path.parent, target_is_directory=True)
    assert rfiles._inside(tmp_path, rel) is None


def test_a_manifest_that_is_not_ours_removes_nothing(tmp_path: Path) -> None:
    keep = tmp_path / "fig6_trajectories_fuzzy_traction.png"
    keep.write_bytes(b"mine")
    for text in ('{"files": ["fig6_trajectories_fuzzy_traction.png"]}', "[" * 5000, "\xff"):
        (tmp_path / rfiles.MANIFEST).write_text(text, errors="surrogateescape")
        said: list[str] = []
        rfiles.reproduce(tmp_path, FUZZY_ONLY, said.append)
        assert keep.read_bytes() == b"mine"
        # The run's own manifest replaces the foreign one; put the foreign one back next time.
        assert (
            json.loads((tmp_path / rfiles.MANIFEST).read_text())["format"] == rfiles.MANIFEST_FORMAT
        )


def test_a_file_in_the_way_of_a_result_folder_is_one_error(tmp_path: Path) -> None:
    (tmp_path / "sim1").write_text("a file where the run puts a folder")
    with pytest.raises(rep.AntislipInputError, match="'sim1' is in the way"):
        rfiles.reproduce(tmp_path, rep.ReproduceConfig(sim1_steps=200, variants=("paper",)), print)
    assert (tmp_path / "sim1").read_text().startswith("a file")
    assert not (tmp_path / "metrics.json").exists()


def test_weights_are_recorded_by_name_and_content_not_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    quiet = lambda _: None  # noqa: E731
    cfg = rep.ReproduceConfig(sim1_steps=300, variants=("paper",), controllers=("dhp",))
    rfiles.reproduce(tmp_path / "learn", cfg, quiet)
    weights = tmp_path / "learn" / "sim1" / "weights.npz"
    (tmp_path / "a").mkdir()
    monkeypatch.chdir(tmp_path)
    rel = rep.ReproduceConfig(
        variants=("paper",), controllers=("dhp",), weights="learn/sim1/weights.npz"
    )
    rfiles.reproduce(tmp_path / "r1", rel, quiet)
    monkeypatch.chdir(tmp_path / "a")
    absolute = rep.ReproduceConfig(variants=("paper",), controllers=("dhp",), weights=str(weights))
    rfiles.reproduce(tmp_path / "r2", absolute, quiet)
    for name in ("metrics.json", "REPORT.md"):
        one, two = (tmp_path / "r1" / name).read_bytes(), (tmp_path / "r2" / name).read_bytes()
        assert one == two, name
        assert str(tmp_path).encode() not in one
    cfg_out = json.loads((tmp_path / "r1" / "metrics.json").read_text())["config"]
    assert cfg_out["weights_file"] == "weights.npz"
    import hashlib

    assert cfg_out["weights_sha256"] == hashlib.sha256(weights.read_bytes()).hexdigest()
    assert cfg_out["weights_sha256"] in (tmp_path / "r1" / "REPORT.md").read_text()


def test_a_linked_result_folder_is_refused_and_nothing_lands_outside(tmp_path: Path) -> None:
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "sim1").symlink_to(elsewhere, target_is_directory=True)
    (out / ".incomplete").write_text("a file with the old staging folder's name")
    with pytest.raises(rep.AntislipInputError, match="'sim1' is in the way"):
        rfiles.reproduce(out, rep.ReproduceConfig(sim1_steps=200, variants=("paper",)), print)
    assert list(elsewhere.iterdir()) == []
    assert sorted(p.name for p in out.iterdir()) == [".incomplete", "sim1"]
    # Without the link the run goes through, and the user's file keeps its name.
    (out / "sim1").unlink()
    rfiles.reproduce(out, FUZZY_ONLY, lambda _: None)
    assert (out / ".incomplete").read_text().startswith("a file")

"""Monte Carlo studies: records, CSV, figures, the command line and its bad input."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from antislip.app.cli import main
from antislip.experiments.batch import simulation1_batch
from antislip.experiments.learning import simulation1
from antislip.experiments.montecarlo import (
    random_road,
    simulation1_study,
    simulation2_study,
    summarize,
)
from antislip.experiments.progress import ProgressBar
from antislip.names import PAPER_VARIANTS


def test_simulation1_study_records_match_the_batch():
    res = simulation1_study(5, seed=10, steps=3200)
    b = simulation1_batch(np.arange(10, 15), steps=3200)
    assert [r.seed for r in res.records] == list(range(10, 15))
    np.testing.assert_array_equal(res.column("rms_v_error"), b.rms_v_error)
    s = summarize(res)
    assert s["runs"] == 5
    assert s["success_rate"] == pytest.approx(b.success.mean())


def test_random_roads_are_seeded_per_road_and_in_range():
    a = random_road(
        np.random.default_rng(np.random.SeedSequence(1).spawn(3)[2]), (0.2, 0.5), (1, 2)
    )
    b = random_road(
        np.random.default_rng(np.random.SeedSequence(1).spawn(9)[2]), (0.2, 0.5), (1, 2)
    )
    np.testing.assert_array_equal(a[0], b[0])
    assert np.all((a[0] >= 0.2) & (a[0] <= 0.5))
    widths = np.diff(a[1])
    assert a[1][0] == 0.0 and np.all((widths >= 1) & (widths <= 2))


@pytest.mark.slow
def test_simulation2_study_covers_every_variant_and_controller():
    start, _ = simulation1(seed=0, steps=3000)
    res = simulation2_study(2, seed=3, dhp_start=start)
    assert len(res.records) == 2 * len(PAPER_VARIANTS) * 3
    groups = {(r.variant, r.controller) for r in res.records}
    assert groups == {(v, c) for v in PAPER_VARIANTS for c in ("fuzzy", "pi", "dhp")}
    assert all(r.max_distance is not None and r.max_distance >= 0 for r in res.records)
    # The same road under a larger study is the same road (child seeds per road).
    more = simulation2_study(3, seed=3, dhp_start=start, controllers=("pi",), variants=("paper",))
    first = [r for r in res.records if r.controller == "pi" and r.variant == "paper"]
    assert [r.rho_1 for r in more.records[:2]] == [r.rho_1 for r in first]
    assert [r.max_distance for r in more.records[:2]] == [r.max_distance for r in first]


def test_montecarlo_command_writes_csv_summary_and_figures(tmp_path, capsys):
    rc = main(["montecarlo", "--runs", "3", "--steps", "3100", "--quiet", "--out", str(tmp_path)])
    assert rc == 0
    rows = list(csv.DictReader((tmp_path / "runs.csv").read_text().splitlines()))
    assert [int(r["seed"]) for r in rows] == [0, 1, 2]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["summary"]["runs"] == 3
    for m in ("rms_v_error", "rms_omega_error", "weights_settled_step"):
        assert (tmp_path / f"sim1_{m}.png").stat().st_size > 0
    out = capsys.readouterr().out
    assert "success" in out
    assert "\\n" not in out and out.count("\n") > 2  # the summary table's own lines


def test_montecarlo_sim2_command(tmp_path, capsys):
    rc = main(["montecarlo", "--study", "sim2", "--runs", "1", "--controllers", "fuzzy,pi",
               "--variants", "traction", "--rho-range", "0.2,0.6", "--quiet", "--out",
               str(tmp_path)])  # fmt: skip
    assert rc == 0
    rows = list(csv.DictReader((tmp_path / "runs.csv").read_text().splitlines()))
    assert {r["controller"] for r in rows} == {"fuzzy", "pi"}
    assert all(0.2 <= float(r["rho_3"]) <= 0.6 for r in rows)
    assert (tmp_path / "sim2_max_distance_traction.png").exists()
    assert "traction/pi" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args",
    [
        ["--runs", "0"],
        ["--study", "sim3"],
        ["--study", "sim2", "--rho-range", "0,1"],
        ["--study", "sim2", "--rho-range", "0.5,1.2"],
        ["--study", "sim2", "--rho-range", "0.8,0.5"],
        ["--study", "sim2", "--controllers", "lqr"],
        ["--study", "sim2", "--variants", "ice"],
        ["--steps", "-5"],
        ["--threads", "0"],
        ["--rho-range", "x"],
    ],
)
def test_montecarlo_bad_input_is_one_line_and_exit_2(args, tmp_path, capsys):
    try:
        rc = main(["montecarlo", *args, "--quiet", "--out", str(tmp_path)])
    except SystemExit as exc:  # argparse refuses malformed values itself
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err and len(err.splitlines()) == 1


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_updates_in_place_on_a_terminal_and_is_quiet_otherwise():
    tty = _Tty()
    bar = ProgressBar("x", stream=tty)
    bar(1, 4)
    bar(4, 4)
    bar.close()
    text = tty.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and "100.0%" in text
    pipe = io.StringIO()
    quiet = ProgressBar("x", stream=pipe)
    quiet(1, 2)
    quiet.close()
    assert pipe.getvalue() == ""

"""The suite's scenario figure says only what it draws: its slip panel's bars are the table's
figures (issue 26: it said "dashed: spinning" over an unreadable overlay of series)."""

from __future__ import annotations

import numpy as np
import pytest

from antislip.control.spec import pi_controller
from antislip.experiments.suite import SuiteEntry, SuiteResult
from antislip.experiments.suite_metrics import METRICS
from antislip.experiments.suite_plots import SLIP_BARS, scenario_figure


def _result(seeds: int) -> SuiteResult:
    rng = np.random.default_rng(5)
    values = rng.uniform(0.5, 3.0, (1, 3, seeds, len(METRICS)))
    status = np.full((1, 3, seeds), -1)
    status[0, 1, 0] = 40  # b's seed 0 diverged: its figures are nan
    values[0, 1, 0] = np.nan
    values[0, 2, :, list(METRICS).index("time_spinning")] = 0.0  # c never spins
    entries = tuple(SuiteEntry(n, pi_controller(), f"procedure {n}") for n in "abc")
    return SuiteResult(
        scenarios=("s",), controllers=("a", "b", "c"), metrics=tuple(METRICS),
        values=values, status=status, seeds=seeds, entries=entries,
    )  # fmt: skip


def _texts(fig) -> list[str]:
    return [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]


def test_the_slip_panel_draws_the_tables_figures_as_bars() -> None:
    res = _result(seeds=4)
    fig = scenario_figure(res, "s")
    ax = fig.axes[1]
    bars = list(ax.patches)
    assert len(bars) == len(SLIP_BARS) * 3
    for b, (metric, label, _) in enumerate(SLIP_BARS):
        vals = res.metric(metric)[0]  # (controllers, seeds)
        for j in range(3):
            want = np.nanmean(vals[j])  # over the seeds that finished
            assert bars[3 * b + j].get_width() == pytest.approx(want, rel=1e-12)
        assert label in [t.get_text() for t in ax.get_legend().get_texts()]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == ["a", "b (1 diverged)", "c"]
    assert "0.00" in " ".join(_texts(fig))  # c's zero bar is written, not just invisible
    assert "whiskers min to max" in ax.get_title()


def test_no_text_names_a_line_style_the_figure_does_not_draw() -> None:
    fig = scenario_figure(_result(seeds=1), "s")
    words = " ".join(_texts(fig)).lower()
    assert "dashed" not in words and "dotted" not in words
    assert "whiskers" not in fig.axes[1].get_title()  # one seed: no range is drawn

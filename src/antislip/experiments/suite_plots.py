"""Figures of a suite run: per scenario, the paths on the surface map, slip and velocity error.

The paths and the velocity errors are each controller's seed-0 run (the runs of
`SuiteResult.examples`); the slip panel is bars over all the seeds: per controller, the time
a wheel spins (|slip| > `SPIN_SLIP`) and the time it is over the optimal slip
(`OVER_OPT` times it, [`antislip.experiments.slip_metrics`][]), the figures the leaderboard
holds, since eight overlaid slip series of seed 0 could not be read. The map shades the peak
friction coefficient of the ground (darker: less grip) when a grip map is given:
``(xs, ys, grid)`` with ``grid[j, i]`` the grip at ``(xs[i], ys[j])``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numba import njit

from antislip.experiments.slip_metrics import OVER_OPT
from antislip.experiments.suite import SuiteResult
from antislip.experiments.suite_metrics import SPIN_SLIP
from antislip.model.roads import FieldArrays, surface_value


@njit(cache=True)
def grip_grid(xs: np.ndarray, ys: np.ndarray, field: FieldArrays) -> np.ndarray:
    """Peak friction coefficient of the surface at each (xs[i], ys[j]): ``grid[j, i]``."""
    out = np.empty((ys.shape[0], xs.shape[0]))
    for j in range(ys.shape[0]):
        for i in range(xs.shape[0]):
            out[j, i] = surface_value(xs[i], ys[j], field)[4]
    return out


def _finite(a: np.ndarray, limit: float = 1e6) -> np.ndarray:
    # A diverged run's last rows can be huge: draw only what a figure can hold.
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a) & (np.abs(a) < limit), a, np.nan)


#: The slip figures of a scenario's figure: (metric, bar label, bar colour).
SLIP_BARS = (
    ("time_spinning", f"|slip| > {SPIN_SLIP:g} (spinning)", "0.25"),
    ("time_over_slip_opt", f"|slip| > {OVER_OPT:g} x the optimal slip", "0.7"),
)


def _slip_bars(ax: Any, result: SuiteResult, scenario: str) -> None:
    """Per controller, the time spinning and the time over the optimal slip: the mean over
    the seeds that finished, a bar each, the seeds' range as a whisker."""
    i = result.scenarios.index(scenario)
    ctls = list(result.controllers)
    pos = np.arange(len(ctls), dtype=float)
    height = 0.8 / len(SLIP_BARS)
    for b, (metric, label, color) in enumerate(SLIP_BARS):
        if metric not in result.metrics:
            continue
        vals = result.metric(metric)[i]  # (controllers, seeds); nan where a seed diverged
        ok = np.isfinite(vals)
        n = ok.sum(axis=1)
        mean = np.where(n > 0, np.where(ok, vals, 0.0).sum(axis=1) / np.maximum(n, 1), np.nan)
        lo = np.array([vals[j, ok[j]].min() if n[j] else np.nan for j in range(len(ctls))])
        hi = np.array([vals[j, ok[j]].max() if n[j] else np.nan for j in range(len(ctls))])
        y = pos - 0.4 + height * (b + 0.5)
        whisker = None if result.seeds < 2 else np.array([mean - lo, hi - mean])
        ax.barh(y, np.nan_to_num(mean), height=height, color=color, label=label,
                xerr=whisker, error_kw={"lw": 0.8, "capsize": 2})  # fmt: skip
        for yk, m, top in zip(y, mean, hi, strict=True):  # the value, so a 0 s bar shows
            text = "all diverged" if np.isnan(m) else f"{m:.2f}"
            ax.text(np.nan_to_num(top), yk, f" {text}", va="center", fontsize=6)
    div = result.diverged()[i]
    ax.set_yticks(
        pos,
        [c if d == 0 else f"{c} ({d} diverged)" for c, d in zip(ctls, div, strict=True)],
        fontsize=8,
    )
    ax.invert_yaxis()  # the controllers top to bottom, as the legend lists them
    over = f"mean of {result.seeds} seeds, whiskers min to max" if result.seeds > 1 else "1 seed"
    ax.set(xlabel="time [s]", title=f"time slipping ({over})")
    ax.margins(x=0.12)  # room for the values
    ax.legend(fontsize=7, loc="best")


def scenario_figure(
    result: SuiteResult,
    scenario: str,
    grip: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    path_xy: np.ndarray | None = None,
) -> Figure:
    """Three panels for ``scenario``: the seed-0 paths on the map, each controller's time
    spinning and time over the optimal slip (bars, over the seeds), and the seed-0 v - v_d
    against time; the controllers' legend below the panels."""
    fig = Figure(figsize=(14, 4.8), layout="constrained")
    ax_map, ax_slip, ax_ev = fig.subplots(1, 3, width_ratios=(1.25, 1.0, 1.1))
    if grip is not None:
        xs, ys, grid = grip
        mesh = ax_map.pcolormesh(xs, ys, grid, cmap="Greys_r", shading="auto", vmin=0.0, vmax=1.3)
        fig.colorbar(mesh, ax=ax_map, label="peak friction coefficient")
    lines = []
    for ctl in result.controllers:
        run: Any = result.examples.get((scenario, ctl))
        if run is None:
            continue
        s = run.series
        label = ctl if run.status == "ok" else f"{ctl} (seed 0 diverged)"
        (line,) = ax_map.plot(_finite(s["x"]), _finite(s["y"]), lw=1.3, label=label)
        lines.append(line)
        ev = _finite(s["v"] - s["v_d"])
        ax_ev.plot(s["time"], ev, lw=0.9, color=line.get_color(), alpha=0.85)
    if path_xy is not None:
        (ref,) = ax_map.plot(path_xy[:, 0], path_xy[:, 1], "k--", lw=0.9, label="reference path")
        (end,) = ax_map.plot(path_xy[-1, 0], path_xy[-1, 1], "k*", ms=9, label="end of path")
        lines += [ref, end]
    ax_map.set(xlabel="x [m]", ylabel="y [m]", title=f"{scenario}: paths of seed 0")
    ax_map.set_aspect("equal", adjustable="datalim")
    _slip_bars(ax_slip, result, scenario)
    ax_ev.axhline(0.0, color="k", lw=0.6)
    ax_ev.set(xlabel="time [s]", ylabel="v - v_d [m/s]", title="velocity error of seed 0")
    if lines:
        fig.legend(handles=lines, loc="outside lower center", ncol=min(len(lines), 10),
                   fontsize=8, frameon=False)  # fmt: skip
    return fig


def stress_figure(result: SuiteResult, controller: str) -> Figure:
    """One panel per stress axis for ``controller``: each scenario's deciding figure (mean
    over the seeds) against the axis's multiplier, the other axes at 1; a cell with a
    diverged seed is drawn as a cross at the top of the panel."""
    st = result.stress
    if st is None:
        raise ValueError("the suite ran without stress cells")
    axes = st.axes()
    j = result.controllers.index(controller)
    fig = Figure(figsize=(4.2 * max(1, len(axes)), 3.6), layout="constrained")
    panels = np.atleast_1d(fig.subplots(1, max(1, len(axes)), squeeze=False)[0])
    mean = st.mean()
    crossed = False
    for ax, axis in zip(panels, axes, strict=False):
        ks, cells = st.axis_series(axis)
        for i, sc in enumerate(result.scenarios):
            m = result.metrics.index(result.decisive(i))
            ys = np.array([mean[c, i, j, m] for c in cells])
            (line,) = ax.plot(ks, np.where(np.isfinite(ys), ys, np.nan), "o-", ms=3,
                              label=f"{sc} ({result.decisive(i)})")  # fmt: skip
            bad = [k for k, y in zip(ks, ys, strict=True) if np.isinf(y)]
            if bad:
                fin = ys[np.isfinite(ys)]
                top = float(fin.max()) if fin.size else 0.0
                ax.plot(bad, [top] * len(bad), "x",
                        color=line.get_color(), ms=8)  # fmt: skip
                crossed = True
        ax.set(xlabel=f"{axis} multiplier", ylabel="deciding figure [m]", title=axis)
    handles, _ = panels[0].get_legend_handles_labels()
    if crossed:  # say what a cross is, where one is drawn
        handles.append(Line2D([], [], color="k", marker="x", ls="", label="a seed diverged"))
    panels[0].legend(handles=handles, fontsize=7, loc="best")
    fig.suptitle(f"{controller}: deciding figure under stress (mean over seeds)")
    return fig


__all__ = ["SLIP_BARS", "grip_grid", "scenario_figure", "stress_figure"]

"""Figures. Every function takes a result record and an optional ``Axes`` and returns the Figure.

No figure fails on the values of a run that went wrong: values beyond `PLOT_LIMIT` in
magnitude (or not finite) are left out of the drawing, and the axes say how many were.
"""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from antislip.control.path import PathParams
from antislip.errors import AntislipInputError
from antislip.experiments.metrics import (
    MIN_SEGMENT,
    deviation_from,
    distance_to_bounded_path,
    path_arc_length,
    path_end,
)
from antislip.model.params import VehicleParams
from antislip.model.roads import FIVE_BAND_EDGES, AntiSlipField, wheel_contacts

RHO_CMAP = "RdYlGn"
#: Largest magnitude drawn: matplotlib's transforms overflow long before 1e308, and no
#: quantity of a working run (metres, m/s, N m, weights) comes near 1e9.
PLOT_LIMIT = 1e9


def drawable(*arrays: Any) -> tuple[list[np.ndarray], int]:
    """Float copies of equal-length ``arrays`` with every row that has a value beyond
    `PLOT_LIMIT` (or not finite) set to NaN, and the number of such rows.

    NaN is a gap in a matplotlib line, so a line stops where its values leave the range.
    """
    cols = [np.array(a, dtype=float, copy=True).reshape(-1) for a in arrays]
    bad = np.zeros(cols[0].shape, dtype=bool) if cols else np.zeros(0, dtype=bool)
    for c in cols:
        bad |= ~(np.abs(np.nan_to_num(c, nan=np.inf)) <= PLOT_LIMIT)
    for c in cols:
        c[bad] = np.nan
    return cols, int(np.count_nonzero(bad))


def note_left_out(ax: Axes, n: int, what: str = "points") -> None:
    """Say on ``ax`` that ``n`` points were not drawn (nothing when ``n == 0``)."""
    if n:
        ax.text(
            0.01, 0.01, f"{n} {what} beyond +-{PLOT_LIMIT:.0e} or not finite: not drawn",
            transform=ax.transAxes, fontsize=7, color="firebrick", va="bottom", ha="left",
        )  # fmt: skip


def _axes(ax: Axes | None, figsize: tuple[float, float] = (6.0, 6.0)) -> tuple[Figure, Axes]:
    if ax is not None:
        fig = ax.get_figure()
        assert isinstance(fig, Figure)
        return fig, ax
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def draw_zone_map(
    field: AntiSlipField, extent: tuple[float, float, float, float], ax: Axes, n: int = 300
) -> Any:
    """Shade rho(x, y) over ``extent = (x0, x1, y0, y1)``; returns the image for a colour bar."""
    x0, x1, y0, y1 = extent
    xs = np.linspace(x0, x1, n)
    ys = np.linspace(y0, y1, n)
    img = np.array([[field(x, y) for x in xs] for y in ys])
    return ax.imshow(
        img,
        origin="lower",
        extent=extent,
        cmap=RHO_CMAP,
        vmin=0.0,
        vmax=1.0,
        alpha=0.35,
        aspect="auto",
    )


def path_extent(
    xs: list[np.ndarray], ys: list[np.ndarray], margin: float = 1.0
) -> tuple[float, float, float, float]:
    """A square-ish box around all the given paths (their drawable points)."""
    x = np.concatenate([np.ravel(a) for a in xs]) if xs else np.zeros(0)
    y = np.concatenate([np.ravel(a) for a in ys]) if ys else np.zeros(0)
    (x, y), _ = drawable(x, y)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size == 0:
        x, y = np.zeros(1), np.zeros(1)  # nothing drawable: a box about the origin
    x0, x1, y0, y1 = x.min() - margin, x.max() + margin, y.min() - margin, y.max() + margin
    half = max(x1 - x0, y1 - y0) / 2
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return cx - half, cx + half, cy - half, cy + half


def plot_path(
    run: Any,
    field: AntiSlipField,
    ax: Axes | None = None,
    title: str | None = None,
    b: float = VehicleParams.b,
) -> Figure:
    """The robot's path over the zone map, wheel tracks coloured by their anti-slip factor.

    ``run`` is any record with ``x, y, theta, rho_l, rho_r`` arrays (any run); ``b``
    is the robot's half axle width [m] (Table 1's by default).
    """
    fig, ax = _axes(ax)
    (x, y, th, rho_l, rho_r), n_out = drawable(run.x, run.y, run.theta, run.rho_l, run.rho_r)
    # The same contact points as the physics (eqs. 19/20 with the erratum), on whole arrays.
    contacts: Any = wheel_contacts  # typed for floats; compiled for whole arrays too
    xl, yl, xr, yr = (np.asarray(c) for c in contacts(x, y, th, b))
    extent = path_extent([xl, xr], [yl, yr])
    im = draw_zone_map(field, extent, ax)
    ax.plot(x, y, color="k", lw=1.0, label="axle centre")
    ax.scatter(xl, yl, c=rho_l, cmap=RHO_CMAP, vmin=0, vmax=1, s=4, marker="o", label="left wheel")
    ax.scatter(xr, yr, c=rho_r, cmap=RHO_CMAP, vmin=0, vmax=1, s=4, marker="s", label="right wheel")
    if x.size and np.isfinite(x[0]):
        ax.plot(x[0], y[0], "k>", ms=8)
    note_left_out(ax, n_out)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize="small")
    fig.colorbar(im, ax=ax, label="anti-slip factor rho")
    ax.set_title(title or f"path on {field.name}")
    return fig


def close(fig: Figure) -> None:
    """Release a figure made with pyplot (figures made here need no closing)."""
    plt.close(fig)


def plot_learning_tracking(run: Any, fig: Figure | None = None) -> Figure:
    """Velocity tracking of a learning run: v, omega against commands, and the errors.

    ``run`` is a [`RunResult`][antislip.result.RunResult] of a learning run.
    """
    fig = fig or Figure(figsize=(9.0, 7.5), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    names = ("time", "v_d", "v", "omega_d", "omega", "tau_l", "tau_r")
    (t, v_d, v, w_d, w, tau_l, tau_r), n_out = drawable(*(run.series[k] for k in names))
    axes[0].plot(t, v_d, "k--", lw=1, label="v_d")
    axes[0].plot(t, v, lw=1, label="v")
    axes[0].set_ylabel("v [m/s]")
    axes[1].plot(t, w_d, "k--", lw=1, label="omega_d")
    axes[1].plot(t, w, lw=1, label="omega")
    axes[1].set_ylabel("omega [rad/s]")
    axes[2].semilogy(t, np.abs(v - v_d) + 1e-12, lw=0.8, label="|v - v_d|")
    axes[2].semilogy(t, np.abs(w - w_d) + 1e-12, lw=0.8, label="|omega - omega_d|")
    axes[2].set_ylabel("|error|")
    axes[3].plot(t, tau_l, lw=0.8, label="tau_l")
    axes[3].plot(t, tau_r, lw=0.8, label="tau_r")
    note_left_out(axes[0], n_out, "steps")
    axes[3].set_ylabel("torque [N m]")
    axes[3].set_xlabel("time [s]")
    dt = float(run.series["time"][1] - run.series["time"][0]) if t.size > 1 else 0.01
    for ax in axes:
        ax.axvline(3000 * dt, color="grey", lw=0.8, ls=":")
        ax.legend(loc="upper right", fontsize="small")
    m = run.metrics
    fig.suptitle(
        f"Simulation 1, seed {m['seed']}: {m['status']}; RMS after step 3000: "
        f"v {m['rms_v_error']:.4f} m/s, omega {m['rms_omega_error']:.4f} rad/s"
        if m["rms_v_error"] is not None
        else f"Simulation 1, seed {m['seed']}: {m['status']}"
    )
    return fig


def plot_learning_weights(run: Any, fig: Figure | None = None) -> Figure:
    """Action- and verification-network weights over the sampling steps of a learning run."""
    fig = fig or Figure(figsize=(9.0, 6.0), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    k = np.asarray(run.weight_steps)
    n_out = 0
    for ax, w in zip(axes, (run.action_weights, run.verification_weights), strict=True):
        w = np.asarray(w, dtype=float).reshape(k.size, -1)
        cols, n = drawable(*w.T) if w.shape[1] else ([], 0)
        ax.plot(k, np.column_stack(cols) if cols else w, lw=0.8)
        n_out += n
    note_left_out(axes[0], n_out, "logged steps")
    axes[0].set_ylabel("action weights")
    axes[1].set_ylabel("verification weights")
    axes[1].set_xlabel("sampling step k")
    settled = run.metrics.get("weights_settled_step")
    for ax in axes:
        ax.axvline(3000, color="grey", lw=0.8, ls=":", label="step 3000")
        if settled is not None:
            ax.axvline(settled, color="r", lw=0.8, ls="--", label=f"settled at {settled}")
        ax.legend(loc="upper right", fontsize="small")
    fig.suptitle("network weights during learning from scratch")
    return fig


ROAD_STYLES = {
    "road1": ("tab:green", "-"),
    "road2": ("tab:orange", "--"),
    "road3": ("tab:blue", "-."),
}


def _path_of(run: Any) -> PathParams | None:
    conf = getattr(run, "settings", {}) or {}
    return PathParams(**conf["path"]) if "path" in conf else None


def _draw_reference(ax: Axes, run: Any, path: PathParams | None) -> None:
    """The reference path (dotted) and, where known, its end point (a star)."""
    (xr, yr), _ = drawable(run.x_ref, run.y_ref)
    ax.plot(xr, yr, color="k", lw=0.8, ls=":", label="reference")
    if path is not None:
        xe, ye = path_end(path)
        ax.plot(xe, ye, "k*", ms=11, label=f"path end ({xe:g}, {ye:g})")


def _band_rho(fields: dict[str, AntiSlipField]) -> list[tuple[float, str]]:
    """Per band of the five-band layout: (a y inside it [m], 'road2 0.6, road3 1')."""
    edges = FIVE_BAND_EDGES
    mids = [edges[0] - 0.5, *((lo + hi) / 2 for lo, hi in zip(edges[:-1], edges[1:], strict=True))]
    mids.append(edges[-1] + 1.0)
    return [(y, ", ".join(f"{rd} {f(0.0, y):g}" for rd, f in fields.items())) for y in mids]


def plot_trajectories(
    runs: dict[str, Any],
    ax: Axes | None = None,
    title: str | None = None,
    fields: dict[str, AntiSlipField] | None = None,
) -> Figure:
    """Figs. 6/7: the tracked paths on several roads, with the reference and zone edges.

    ``runs`` maps a road name to a tracking [`RunResult`][antislip.result.RunResult]; with
    ``fields`` (road name to its field) each zone is labelled with every road's rho there.
    The reference's end point is marked, so a robot that stops short or coasts past it shows.
    """
    fig, ax = _axes(ax, (6.5, 6.5))
    first = next(iter(runs.values()))
    _draw_reference(ax, first, _path_of(first))
    labels = _band_rho(fields) if fields else None
    for i, e in enumerate(FIVE_BAND_EDGES):
        ax.axhline(e, color="grey", lw=0.6)
        if not labels:
            ax.text(0.0, e, f" zone {i + 1} | zone {i + 2}", fontsize=7, va="bottom", color="grey")
    for i, (y_band, lab) in enumerate(labels or []):
        ax.text(
            0.01, y_band, f"zone {i + 1}, rho: {lab}", transform=ax.get_yaxis_transform(),
            fontsize=6, va="center", color="dimgrey",
        )  # fmt: skip
    n_out = 0
    for name, r in runs.items():
        color, ls = ROAD_STYLES.get(name, (None, "-"))
        (x, y), n = drawable(r.x, r.y)
        n_out += n
        ax.plot(x, y, color=color, ls=ls, lw=1.3, label=name)
    note_left_out(ax, n_out)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="lower right", fontsize="small")
    ax.set_title(title or "left-turn trajectories")
    return fig


def plot_road_deviation(
    runs: dict[str, Any],
    fields: dict[str, AntiSlipField],
    path: PathParams,
    title: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """What slip did to one controller's runs, drawn so the eye can see it.

    Top row, one panel per road: the road's zones shaded by rho, the reference path and its
    end point, the road's path and (grey) the road-1 path. Bottom left: the distance from
    the road-1 run at the same instant, against the arc length of the road-1 run's position
    along the path (the overlaid paths of Figs. 6/7 hide millimetres). Bottom right: each
    run's distance to the path itself (ends included); past the path's length a robot is
    coasting beyond the end point.
    """
    fig = fig or Figure(figsize=(12.0, 8.5), layout="constrained")
    names = list(runs)
    gs = fig.add_gridspec(2, 2 * len(names), height_ratios=(1.3, 1.0))
    base = runs.get("road1")
    xs = [np.ravel(r.x) for r in runs.values()] + [np.array([0.0, path_end(path)[0]])]
    ys = [np.ravel(r.y) for r in runs.values()] + [np.array([0.0, path_end(path)[1]])]
    extent = path_extent(xs, ys)
    im = None
    maps = []
    for i, name in enumerate(names):
        ax = fig.add_subplot(gs[0, 2 * i : 2 * i + 2])
        maps.append(ax)
        if name in fields:
            im = draw_zone_map(fields[name], extent, ax, n=150)
            for y_band, lab in _band_rho({name: fields[name]}):
                rho_text = lab.split(" ", 1)[1]
                ax.text(extent[1], y_band, f"rho {rho_text} ", fontsize=7, ha="right", va="center")
        _draw_reference(ax, runs[name], path)
        if base is not None and name != "road1":
            (bx, by), _ = drawable(base.x, base.y)
            ax.plot(bx, by, color="grey", lw=1.0, label="road1")
        color, ls = ROAD_STYLES.get(name, (None, "-"))
        (x, y), n_out = drawable(runs[name].x, runs[name].y)
        ax.plot(x, y, color=color, ls=ls, lw=1.3, label=name)
        note_left_out(ax, n_out)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_title(name, fontsize="medium")
        ax.legend(loc="upper left", fontsize=6)
    if im is not None:
        fig.colorbar(
            im, ax=maps, label="anti-slip factor rho", shrink=0.3, aspect=30, location="top"
        )
    ax_dev = fig.add_subplot(gs[1, : len(names)])
    ax_end = fig.add_subplot(gs[1, len(names) :])
    length = path.length
    n_out = 0
    if base is not None:
        s_base = path_arc_length(base.x, base.y, path)
        for name in names:
            if name == "road1":
                continue
            dev = deviation_from(runs[name], base)
            color, ls = ROAD_STYLES.get(name, (None, "-"))
            (s_, d_), n = drawable(s_base[: dev.size], dev)
            n_out += n
            ax_dev.plot(s_, 1000.0 * d_, color=color, ls=ls, lw=1.2, label=f"{name} - road1")
    else:
        ax_dev.text(0.5, 0.5, "no road-1 run", transform=ax_dev.transAxes, ha="center")
    note_left_out(ax_dev, n_out)
    ax_dev.set_xlabel("arc length of the road-1 position [m]")
    ax_dev.set_ylabel("distance from the road-1 run [mm]")
    n_out = 0
    for name in names:
        r = runs[name]
        (s_, d_), n = drawable(
            path_arc_length(r.x, r.y, path), distance_to_bounded_path(r.x, r.y, path)
        )
        n_out += n
        color, ls = ROAD_STYLES.get(name, (None, "-"))
        ax_end.plot(s_, d_, color=color, ls=ls, lw=1.2, label=name)
    note_left_out(ax_end, n_out)
    ax_end.set_xlabel("arc length of the position [m]")
    ax_end.set_ylabel("distance to the path [m]")
    for ax in (ax_dev, ax_end):
        ax.axvline(length, color="k", lw=0.8, ls="--", label=f"path end ({length:.2f} m)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    fig.suptitle(title or "deviation caused by slip")
    return fig


def plot_velocity_segments(
    result: Any, quantity: str = "omega", ax: Axes | None = None, title: str | None = None
) -> Figure:
    """Figs. 8-10: v(t) or omega(t) against its command, segment boundaries marked."""
    if quantity not in ("v", "omega"):
        raise AntislipInputError(f"quantity = {quantity!r}; allowed: v, omega")
    fig, ax = _axes(ax, (8.0, 4.0))
    cmd = result.v_d if quantity == "v" else result.omega_d
    val = result.v if quantity == "v" else result.omega
    (t, cmd, val), n_out = drawable(result.time, cmd, val)
    ax.plot(t, cmd, "k--", lw=1.0, label=f"{quantity}_d")
    ax.plot(t, val, lw=1.2, label=quantity)
    note_left_out(ax, n_out)
    for i, (rl, rr, t0, _) in enumerate(result.segments(MIN_SEGMENT)):
        ax.axvline(t0, color="grey", lw=0.6)
        ax.text(
            t0, 0.98, f" seg {i + 1}: ({rl:g}, {rr:g})", transform=ax.get_xaxis_transform(),
            fontsize=7, va="top", ha="left", rotation=90, color="dimgrey",
        )  # fmt: skip
    ax.set_xlabel("time [s]")
    ax.set_ylabel("v [m/s]" if quantity == "v" else "omega [rad/s]")
    ax.legend(loc="lower right", fontsize="small")
    ax.set_title(title or f"{quantity}(t)")
    return fig


def plot_distribution(
    groups: dict[str, np.ndarray],
    quantity: str,
    *,
    kind: str = "box",
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Distribution of one metric per group (e.g. per controller) of a Monte Carlo study.

    ``kind="box"``: one box plot per group; ``"hist"``: overlaid histograms. Non-finite
    values (diverged runs, metrics that do not exist) and values beyond `PLOT_LIMIT`
    are left out and counted in the label.
    """
    if kind not in ("box", "hist"):
        raise AntislipInputError(f"kind = {kind!r} is not allowed; allowed: box, hist")
    fig, ax = _axes(ax, (6.5, 4.0))
    names = list(groups)
    clean = [np.asarray(groups[g], dtype=float) for g in names]
    finite = [c[np.abs(np.nan_to_num(c, nan=np.inf)) <= PLOT_LIMIT] for c in clean]
    labels = [
        f"{g} (n={f.size}" + (f", {c.size - f.size} n/a)" if c.size > f.size else ")")
        for g, c, f in zip(names, clean, finite, strict=True)
    ]
    if kind == "box":
        shown = [f if f.size else np.array([np.nan]) for f in finite]
        ax.boxplot(shown, showfliers=True)
        ax.set_xticks(range(1, len(names) + 1), labels, rotation=15)
        ax.set_ylabel(quantity)
    else:
        for f, lab in zip(finite, labels, strict=True):
            if f.size:
                ax.hist(f, bins=min(40, max(5, f.size // 5)), alpha=0.5, label=lab)
        ax.set_xlabel(quantity)
        ax.set_ylabel("runs")
        if any(f.size for f in finite):
            ax.legend(fontsize="small")
        else:
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center")
    ax.set_title(title or quantity)
    ax.grid(True, alpha=0.3)
    return fig


def learning_figures(run: Any) -> dict[str, Figure]:
    """A learning run's figures, by file name: the tracking of the commands and the weights."""
    return {
        "tracking.png": plot_learning_tracking(run),
        "weights.png": plot_learning_weights(run),
    }


def tracking_figures(run: Any, road: Any, title: str, b: float) -> dict[str, Figure]:
    """A tracking run's figures, by file name: the path, then v(t) and omega(t) by segment."""
    figs = {"path.png": plot_path(run, road, title=title, b=b)}
    for q in ("v", "omega"):
        figs[f"{q}.png"] = plot_velocity_segments(run, q, title=f"{q}(t), {title}")
    return figs

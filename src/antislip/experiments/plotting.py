"""Figures. Every function takes a result record and an optional ``Axes`` and returns the Figure."""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from antislip.errors import AntislipInputError
from antislip.experiments.metrics import MIN_SEGMENT
from antislip.model.params import VehicleParams
from antislip.model.roads import AntiSlipField, wheel_contacts

RHO_CMAP = "RdYlGn"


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
    """A square-ish box around all the given paths."""
    x = np.concatenate(xs)
    y = np.concatenate(ys)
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
    # The same contact points as the physics (eqs. 19/20 with the erratum), on whole arrays.
    xl, yl, xr, yr = (np.asarray(c) for c in wheel_contacts(run.x, run.y, run.theta, b))
    extent = path_extent([xl, xr], [yl, yr])
    im = draw_zone_map(field, extent, ax)
    ax.plot(run.x, run.y, color="k", lw=1.0, label="axle centre")
    ax.scatter(
        xl, yl, c=run.rho_l, cmap=RHO_CMAP, vmin=0, vmax=1, s=4, marker="o", label="left wheel"
    )
    ax.scatter(
        xr, yr, c=run.rho_r, cmap=RHO_CMAP, vmin=0, vmax=1, s=4, marker="s", label="right wheel"
    )
    ax.plot(run.x[0], run.y[0], "k>", ms=8)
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

    ``run`` is a :class:`~antislip.result.RunResult` of a learning run.
    """
    fig = fig or Figure(figsize=(9.0, 7.5), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    s = run.series
    t = s["time"]
    axes[0].plot(t, s["v_d"], "k--", lw=1, label="v_d")
    axes[0].plot(t, s["v"], lw=1, label="v")
    axes[0].set_ylabel("v [m/s]")
    axes[1].plot(t, s["omega_d"], "k--", lw=1, label="omega_d")
    axes[1].plot(t, s["omega"], lw=1, label="omega")
    axes[1].set_ylabel("omega [rad/s]")
    axes[2].semilogy(t, np.abs(s["v"] - s["v_d"]) + 1e-12, lw=0.8, label="|v - v_d|")
    axes[2].semilogy(
        t, np.abs(s["omega"] - s["omega_d"]) + 1e-12, lw=0.8, label="|omega - omega_d|"
    )
    axes[2].set_ylabel("|error|")
    axes[3].plot(t, s["tau_l"], lw=0.8, label="tau_l")
    axes[3].plot(t, s["tau_r"], lw=0.8, label="tau_r")
    axes[3].set_ylabel("torque [N m]")
    axes[3].set_xlabel("time [s]")
    dt = float(t[1] - t[0]) if t.size > 1 else 0.01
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
    k = run.weight_steps
    axes[0].plot(k, run.action_weights, lw=0.8)
    axes[0].set_ylabel("action weights")
    axes[1].plot(k, run.verification_weights, lw=0.8)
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


def plot_trajectories(
    runs: dict[str, Any], ax: Axes | None = None, title: str | None = None
) -> Figure:
    """Figs. 6/7: the tracked paths on several roads, with the reference and zone edges.

    ``runs`` maps a road name to a tracking :class:`~antislip.result.RunResult`.
    """
    from antislip.model.roads import FIVE_BAND_EDGES

    fig, ax = _axes(ax, (6.5, 6.5))
    first = next(iter(runs.values()))
    ax.plot(first.x_ref, first.y_ref, color="k", lw=0.8, ls=":", label="reference")
    for i, e in enumerate(FIVE_BAND_EDGES):
        ax.axhline(e, color="grey", lw=0.6)
        ax.text(0.0, e, f" zone {i + 1} | zone {i + 2}", fontsize=7, va="bottom", color="grey")
    for name, r in runs.items():
        color, ls = ROAD_STYLES.get(name, (None, "-"))
        ax.plot(r.x, r.y, color=color, ls=ls, lw=1.3, label=name)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="lower right", fontsize="small")
    ax.set_title(title or "left-turn trajectories")
    return fig


def plot_velocity_segments(
    result: Any, quantity: str = "omega", ax: Axes | None = None, title: str | None = None
) -> Figure:
    """Figs. 8-10: v(t) or omega(t) against its command, segment boundaries marked."""
    if quantity not in ("v", "omega"):
        raise AntislipInputError(f"quantity = {quantity!r}; allowed: v, omega")
    fig, ax = _axes(ax, (8.0, 4.0))
    t = result.time
    cmd = result.v_d if quantity == "v" else result.omega_d
    val = result.v if quantity == "v" else result.omega
    ax.plot(t, cmd, "k--", lw=1.0, label=f"{quantity}_d")
    ax.plot(t, val, lw=1.2, label=quantity)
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
    values (diverged runs, metrics that do not exist) are left out and counted in the label.
    """
    if kind not in ("box", "hist"):
        raise AntislipInputError(f"kind = {kind!r} is not allowed; allowed: box, hist")
    fig, ax = _axes(ax, (6.5, 4.0))
    names = list(groups)
    clean = [np.asarray(groups[g], dtype=float) for g in names]
    finite = [c[np.isfinite(c)] for c in clean]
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

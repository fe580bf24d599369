"""Figures. Every function takes a result record and an optional ``Axes`` and returns the Figure."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg", force=False)

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from antislip.roads import AntiSlipField  # noqa: E402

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
    run: Any, field: AntiSlipField, ax: Axes | None = None, title: str | None = None
) -> Figure:
    """The robot's path over the zone map, wheel tracks coloured by their anti-slip factor.

    ``run`` is any record with ``x, y, theta, rho_l, rho_r`` arrays (a Trajectory).
    """
    fig, ax = _axes(ax)
    b = 0.265 if not hasattr(run, "b") else run.b
    xl = run.x - b * np.sin(run.theta)
    yl = run.y + b * np.cos(run.theta)
    xr = run.x + b * np.sin(run.theta)
    yr = run.y - b * np.cos(run.theta)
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

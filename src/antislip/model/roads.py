"""Anti-slip fields rho(x, y): constant fields, zone maps and the three roads of Section 4.

Each zone also carries a road surface ([`Surface`][antislip.model.surfaces.Surface]), which the
``tyre`` variant reads instead of rho: given outright (``surface = ICE``), or, for a zone that
gives only rho, the surface that stands for it (`surface_for_rho`:
dry asphalt at rho = 1, wet asphalt for the paper's 0.6 zones). A zone that gives only a surface
shows ``paper`` and ``traction`` the rho of `rho_for_surface`.

A field is a default value overlaid, in order, by axis-aligned rectangles and then by
polygons; a later zone wins where zones overlap. Rectangles are half-open,
``x_min <= x < x_max`` and ``y_min <= y < y_max`` (bounds may be infinite), so a point on a
shared boundary belongs to exactly one zone. With ``smoothing > 0`` each rectangle's edges are
blended over a band of that width by a C1 smoothstep (the field and its gradient are then
continuous, and the rate terms of eq. (15) are computed from the gradient).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from antislip import _validate
from antislip.errors import AntislipInputError
from antislip.model.surfaces import (
    SURFACE_WIDTH,
    Surface,
    parse_surface,
    rho_for_surface,
    surface_for_rho,
)

#: A field packed for the kernels: one flat float64 array (one array, so that passing it
#: costs one reference-count round trip, not five). Layout:
#: ``[rho_default, smoothing, n_rect, n_poly,`` then ``n_rect`` rows of
#: ``x_min, x_max, y_min, y_max, rho``, then per polygon ``n_vertices, rho, x0, y0, x1, ...``,
#: then the surface table (one row of ``SURFACE_WIDTH`` floats for the default, then one per
#: rectangle and one per polygon, in order), and last the index where that table starts]``.
#: The paper variants read only the part before the surface table.
FieldArrays = np.ndarray
F_HEADER = 4

#: Band edges (in y, metres) of the five-zone layout reconstructed in reading-decisions.md.
FIVE_BAND_EDGES = (0.0, 1.5, 4.0, 7.0)
#: Anti-slip factor of zones 1..5 on each built-in road of Section 4.
ROAD_ZONE_VALUES: dict[str, tuple[float, float, float, float, float]] = {
    "road1": (1.0, 1.0, 1.0, 1.0, 1.0),
    "road2": (1.0, 0.6, 1.0, 0.6, 1.0),
    "road3": (0.6, 1.0, 0.6, 1.0, 0.6),
}


def _zone_values(what: str, rho: float | None, surface: Surface | None) -> float:
    """The zone's rho: as given, or from its surface; one of the two is required."""
    if surface is not None and not isinstance(surface, Surface):
        raise AntislipInputError(f"{what} surface = {surface!r} is not a Surface")
    if rho is None:
        if surface is None:
            raise AntislipInputError(f"{what} needs rho or a surface")
        return rho_for_surface(surface)
    return _validate.anti_slip_factor(f"{what} rho", rho)


@dataclass(frozen=True)
class Rectangle:
    """An axis-aligned zone ``x_min <= x < x_max, y_min <= y < y_max``.

    It has an anti-slip factor ``rho`` and a ``surface``: give either or both (the module
    docstring says how the other is filled in).
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    rho: float | None = None
    surface: Surface | None = None

    def __post_init__(self) -> None:
        for name in ("x_min", "x_max", "y_min", "y_max"):
            v = float(getattr(self, name))
            if np.isnan(v):
                raise AntislipInputError(f"rectangle {name} = nan is not a number")
            object.__setattr__(self, name, v)
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise AntislipInputError(
                f"rectangle bounds x [{self.x_min}, {self.x_max}), y [{self.y_min}, {self.y_max})"
                " are empty; need x_min < x_max and y_min < y_max"
            )
        object.__setattr__(self, "rho", _zone_values("rectangle", self.rho, self.surface))

    @property
    def tyre_surface(self) -> Surface:
        """The surface the ``tyre`` variant reads here."""
        return self.surface or surface_for_rho(_rho(self.rho))


@dataclass(frozen=True)
class Polygon:
    """A polygonal zone (vertices in order, at least 3); even-odd rule.

    Like [`Rectangle`][] it has ``rho``, ``surface`` or both.
    """

    vertices: tuple[tuple[float, float], ...]
    rho: float | None = None
    surface: Surface | None = None

    def __post_init__(self) -> None:
        verts = _validate.finite_array("polygon vertices", self.vertices, (2,))
        if verts.ndim != 2 or verts.shape[0] < 3:
            raise AntislipInputError(
                f"a polygon needs at least 3 vertices (x, y); got shape {verts.shape}"
            )
        object.__setattr__(self, "vertices", tuple(map(tuple, verts.tolist())))
        object.__setattr__(self, "rho", _zone_values("polygon", self.rho, self.surface))

    @property
    def tyre_surface(self) -> Surface:
        """The surface the ``tyre`` variant reads here."""
        return self.surface or surface_for_rho(_rho(self.rho))


def _rho(value: float | None) -> float:
    """A zone's rho after validation (never None there)."""
    return 1.0 if value is None else float(value)


@dataclass(frozen=True)
class AntiSlipField:
    """The anti-slip factor as a function of position, rho(x, y) of Section 2.2.

    Parameters
    ----------
    default : float
        Factor where no zone applies, in (0, 1].
    rectangles, polygons : sequences of zones
        Overlaid in order (rectangles first, then polygons); the last zone containing a
        point sets its factor.
    smoothing : float
        Width [m] of the blend at rectangle edges; 0 gives hard zone boundaries (for the
        ``tyre`` variant a smoothed edge blends the two surfaces' curve coefficients).
    name : str
        A label for reports.
    surface : Surface, optional
        The surface where no zone applies (``tyre``); by default the one standing for
        ``default`` ([`surface_for_rho`][antislip.model.surfaces.surface_for_rho]).
    """

    default: float = 1.0
    rectangles: tuple[Rectangle, ...] = ()
    polygons: tuple[Polygon, ...] = ()
    smoothing: float = 0.0
    name: str = "custom"
    surface: Surface | None = None
    _arrays: FieldArrays = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "default", _validate.anti_slip_factor("default rho", self.default))
        if self.surface is not None and not isinstance(self.surface, Surface):
            raise AntislipInputError(f"default surface = {self.surface!r} is not a Surface")
        object.__setattr__(self, "smoothing", _validate.non_negative("smoothing", self.smoothing))
        object.__setattr__(self, "rectangles", tuple(self.rectangles))
        object.__setattr__(self, "polygons", tuple(self.polygons))
        if self.smoothing > 0.0 and self.polygons:
            raise AntislipInputError(
                "smoothing > 0 is only supported for rectangle zones, not polygons"
            )
        parts: list[float] = [
            self.default,
            self.smoothing,
            len(self.rectangles),
            len(self.polygons),
        ]
        for z in self.rectangles:
            parts += [z.x_min, z.x_max, z.y_min, z.y_max, _rho(z.rho)]
        for poly in self.polygons:
            parts += [len(poly.vertices), _rho(poly.rho)]
            parts += [c for v in poly.vertices for c in v]
        table = len(parts)
        for s in (self.tyre_surface, *(z.tyre_surface for z in self.rectangles)):
            parts += s.packed().tolist()
        for poly in self.polygons:
            parts += poly.tyre_surface.packed().tolist()
        parts.append(table)
        packed = np.array(parts, dtype=np.float64)
        packed.setflags(write=False)
        object.__setattr__(self, "_arrays", packed)

    @property
    def arrays(self) -> FieldArrays:
        """The packed array the compiled kernels take (read-only; see ``FieldArrays``)."""
        return self._arrays

    @property
    def tyre_surface(self) -> Surface:
        """The surface where no zone applies (``tyre``)."""
        return self.surface or surface_for_rho(self.default)

    def __call__(self, x: float, y: float) -> float:
        """rho(x, y)."""
        return float(field_value(float(x), float(y), self._arrays)[0])

    def surface_at(self, x: float, y: float) -> tuple[float, float, float, float, float]:
        """The surface the ``tyre`` variant reads at (x, y): (c1, c2, c3, k_y, mu_peak)."""
        return tuple(float(v) for v in surface_value(float(x), float(y), self._arrays))  # type: ignore[return-value]

    def gradient(self, x: float, y: float) -> tuple[float, float]:
        """(d rho/dx, d rho/dy) at (x, y); zero away from smoothed edges."""
        _, gx, gy = field_value(float(x), float(y), self._arrays)
        return float(gx), float(gy)

    def to_dict(self) -> dict[str, object]:
        """A JSON-friendly description."""
        out: dict[str, object] = {
            "name": self.name,
            "default": self.default,
            "smoothing": self.smoothing,
            "rectangles": [[z.x_min, z.x_max, z.y_min, z.y_max, z.rho] for z in self.rectangles],
            "polygons": [
                {"vertices": [list(v) for v in p.vertices], "rho": p.rho} for p in self.polygons
            ],
        }
        # Surfaces only where given, so that a rho-only road's record is as before.
        if self.surface is not None:
            out["surface"] = self.surface.to_dict()
        zones: list[Rectangle | Polygon] = [*self.rectangles, *self.polygons]
        if any(z.surface is not None for z in zones):
            out["zone_surfaces"] = [
                None if z.surface is None else z.surface.to_dict() for z in zones
            ]
        return out


def constant_field(rho: float) -> AntiSlipField:
    """A road of uniform anti-slip factor ``rho``."""
    return AntiSlipField(default=rho, name=f"constant {rho:g}")


def surface_field(surface: Surface | str) -> AntiSlipField:
    """A road of one surface everywhere (``surface_field("ice")`` is ``road("surface:ice")``)."""
    s = surface if isinstance(surface, Surface) else parse_surface(surface)
    return AntiSlipField(default=rho_for_surface(s), surface=s, name=f"surface:{s.name}")


def five_band_field(
    values: Sequence[float],
    edges: Sequence[float] = FIVE_BAND_EDGES,
    *,
    smoothing: float = 0.0,
    name: str = "five bands",
) -> AntiSlipField:
    """Bands in y (layout of docs/reading-decisions.md): zone 1 ``y < e0``, zone k in
    ``e_{k-2} <= y < e_{k-1}``, ...

    ``values`` has one factor per band, ``len(edges) + 1`` of them; ``edges`` must increase.
    """
    vals = [float(v) for v in values]
    eds = [_validate.finite("band edge", e) for e in edges]
    if len(vals) != len(eds) + 1:
        raise AntislipInputError(
            f"{len(eds)} band edges need {len(eds) + 1} values; got {len(vals)}"
        )
    if any(b <= a for a, b in zip(eds, eds[1:], strict=False)):
        raise AntislipInputError(f"band edges {eds} must be strictly increasing")
    # Band 1 is the default; band k >= 2 is the half-plane y >= e_{k-1} laid over the bands
    # below it (a later zone wins). Each edge is then blended once, between its two
    # neighbours, and the hard field is exactly "e_{k-2} <= y < e_{k-1}".
    rects = tuple(
        Rectangle(-np.inf, np.inf, lo, np.inf, v) for lo, v in zip(eds, vals[1:], strict=True)
    )
    return AntiSlipField(default=vals[0], rectangles=rects, smoothing=smoothing, name=name)


def road(name: str, *, smoothing: float = 0.0) -> AntiSlipField:
    """A built-in road by name: ``road1``, ``road2``, ``road3`` (Section 4), or one surface.

    ``surface:NAME`` (``surface:ice``, ...) or ``surface:c1,c2,c3[,k_y]`` is that surface
    everywhere ([`surface_field`][]). Under ``tyre`` the zones of the paper's roads are dry
    asphalt (rho = 1) and wet asphalt (rho = 0.6), see
    `PAPER_ZONE_SURFACES`.
    """
    if isinstance(name, str) and name.startswith("surface:"):
        return surface_field(name.split(":", 1)[1])
    try:
        values = ROAD_ZONE_VALUES[name]
    except (KeyError, TypeError):
        raise AntislipInputError(
            f"unknown road {name!r}; allowed: {', '.join(ROAD_ZONE_VALUES)}"
        ) from None
    return five_band_field(values, smoothing=smoothing, name=name)


def parse_road(spec: str, *, smoothing: float = 0.0) -> AntiSlipField:
    """A road from a command-line spec: a built-in name, ``surface:NAME`` or ``constant:RHO``."""
    if spec.startswith("constant:"):
        value = spec.split(":", 1)[1]
        try:
            rho = float(value)
        except ValueError:
            raise AntislipInputError(f"road {spec!r}: {value!r} is not a number") from None
        return constant_field(rho)
    return road(spec, smoothing=smoothing)


@njit(cache=True)
def _smoothstep(z: float) -> tuple[float, float]:
    """C1 step from 0 (z <= -1/2) to 1 (z >= 1/2) and its derivative dS/dz."""
    if z <= -0.5:
        return 0.0, 0.0
    if z >= 0.5:
        return 1.0, 0.0
    s = z + 0.5
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s)


@njit(cache=True)
def _edge_weight(x: float, lo: float, hi: float, width: float) -> tuple[float, float]:
    """Membership of ``x`` in ``[lo, hi)`` (blended over ``width``) and its x-derivative."""
    if width <= 0.0:
        return (1.0 if lo <= x < hi else 0.0), 0.0
    s_lo, ds_lo = (1.0, 0.0) if math.isinf(lo) else _smoothstep((x - lo) / width)
    s_hi, ds_hi = (1.0, 0.0) if math.isinf(hi) else _smoothstep((hi - x) / width)
    return s_lo * s_hi, (ds_lo * s_hi - s_lo * ds_hi) / width


@njit(cache=True)
def _in_polygon(x: float, y: float, f: np.ndarray, start: int, n: int) -> bool:
    """Even-odd test of (x, y) against the n vertices stored as x, y pairs from f[start]."""
    inside = False
    j = start + 2 * (n - 1)
    for i in range(start, start + 2 * n, 2):
        xi, yi = f[i], f[i + 1]
        xj, yj = f[j], f[j + 1]
        if (yi > y) != (yj > y):
            x_cross = xi + (y - yi) * (xj - xi) / (yj - yi)
            if x < x_cross:
                inside = not inside
        j = i
    return inside


@njit(cache=True)
def field_value(x: float, y: float, f: FieldArrays) -> tuple[float, float, float]:
    """rho(x, y) and its gradient (d rho/dx, d rho/dy) for a packed field."""
    rho = f[0]
    width = f[1]
    n_rect = int(f[2])
    n_poly = int(f[3])
    gx = 0.0
    gy = 0.0
    o = F_HEADER
    for _ in range(n_rect):
        wx, dwx = _edge_weight(x, f[o], f[o + 1], width)
        if wx != 0.0:
            wy, dwy = _edge_weight(y, f[o + 2], f[o + 3], width)
            w = wx * wy
            if w != 0.0:
                val = f[o + 4]
                # rho <- (1 - w) rho + w val, differentiated by the product rule.
                gx = (1.0 - w) * gx + (val - rho) * dwx * wy
                gy = (1.0 - w) * gy + (val - rho) * wx * dwy
                rho = (1.0 - w) * rho + w * val
        o += 5
    for _ in range(n_poly):
        n = int(f[o])
        if _in_polygon(x, y, f, o + 2, n):
            rho = f[o + 1]
            gx = 0.0
            gy = 0.0
        o += 2 + 2 * n
    return rho, gx, gy


@njit(cache=True, inline="always")
def hard_field_value(x: float, y: float, f: FieldArrays) -> float:
    """rho(x, y) of a packed field with hard edges (``smoothing = 0``): [`field_value`][]'s rho.

    With hard edges a zone's weight is 0 or 1, so the overlay of [`field_value`][] gives the
    value of the last zone that holds the point, exactly (its gradient is zero). The
    polygons (laid last) are tested first; the rectangles are scanned from the last one back
    and the scan stops at the first that holds the point.
    """
    n_rect = int(f[2])
    n_poly = int(f[3])
    if n_rect == 0 and n_poly == 0:
        return f[0]
    o = F_HEADER + 5 * n_rect
    found = False
    rho = f[0]
    for _ in range(n_poly):
        n = int(f[o])
        if _in_polygon(x, y, f, o + 2, n):
            rho = f[o + 1]
            found = True
        o += 2 + 2 * n
    if found:
        return rho
    o = F_HEADER + 5 * (n_rect - 1)
    for _ in range(n_rect):
        if f[o] <= x < f[o + 1] and f[o + 2] <= y < f[o + 3]:
            return f[o + 4]
        o -= 5
    return rho


@njit(cache=True, inline="always")
def surface_value(x: float, y: float, f: FieldArrays) -> tuple[float, float, float, float, float]:
    """The surface (c1, c2, c3, k_y, mu_peak) at (x, y) for a packed field.

    The zones are laid over each other as in [`field_value`][] (a later zone wins; a
    smoothed rectangle edge blends the two rows of coefficients with the same weight).
    """
    o_s = int(f[f.shape[0] - 1])
    width = f[1]
    n_rect = int(f[2])
    n_poly = int(f[3])
    c1, c2, c3, ky, mp = f[o_s], f[o_s + 1], f[o_s + 2], f[o_s + 3], f[o_s + 4]
    o = F_HEADER
    row = o_s + SURFACE_WIDTH
    for _ in range(n_rect):
        wx, _dwx = _edge_weight(x, f[o], f[o + 1], width)
        if wx != 0.0:
            wy, _dwy = _edge_weight(y, f[o + 2], f[o + 3], width)
            w = wx * wy
            if w != 0.0:
                u = 1.0 - w
                c1 = u * c1 + w * f[row]
                c2 = u * c2 + w * f[row + 1]
                c3 = u * c3 + w * f[row + 2]
                ky = u * ky + w * f[row + 3]
                mp = u * mp + w * f[row + 4]
        o += 5
        row += SURFACE_WIDTH
    for _ in range(n_poly):
        n = int(f[o])
        if _in_polygon(x, y, f, o + 2, n):
            c1, c2, c3, ky, mp = f[row], f[row + 1], f[row + 2], f[row + 3], f[row + 4]
        o += 2 + 2 * n
        row += SURFACE_WIDTH
    return c1, c2, c3, ky, mp


@njit(cache=True)
def contacts_from_heading(
    x: float, y: float, cos_theta: float, sin_theta: float, b: float
) -> tuple[float, float, float, float]:
    """[`wheel_contacts`][] from the heading's cosine and sine (the hot path has them)."""
    return x - b * sin_theta, y + b * cos_theta, x + b * sin_theta, y - b * cos_theta


@njit(cache=True)
def wheel_contacts(x: float, y: float, theta: float, b: float) -> tuple[float, float, float, float]:
    """Contact points (x_l, y_l, x_r, y_r) of the left and right driving wheels.

    Eqs. (19)/(20) with the erratum of docs/reading-decisions.md: the left wheel is the one on
    the left of the heading, ``(x - b sin(theta), y + b cos(theta))``; the right one is its mirror.
    """
    return contacts_from_heading(x, y, np.cos(theta), np.sin(theta), b)

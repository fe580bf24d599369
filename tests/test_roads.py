"""Anti-slip fields rho(x, y): exact zone values, zone geometry, smoothing and derivatives."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import antislip
from antislip.model.integrate import anti_slip_factors
from antislip.model.roads import (
    FIVE_BAND_EDGES,
    ROAD_ZONE_VALUES,
    AntiSlipField,
    Polygon,
    Rectangle,
    five_band_field,
    parse_road,
)

SETTINGS = settings(max_examples=200, deadline=None)
P = antislip.VehicleParams().packed()
xs = st.floats(min_value=-1e6, max_value=1e6)

# The zone a y coordinate belongs to: zone 1 y < 0, 2: 0 <= y < 1.5, 3: 1.5 <= y < 4,
# 4: 4 <= y < 7, 5: y >= 7 (reading-decisions.md), written out rather than computed from the edges.
ZONE_PROBES = [
    (-1e9, 1),
    (-1.0, 1),
    (np.nextafter(0.0, -1.0), 1),
    (0.0, 2),
    (0.75, 2),
    (np.nextafter(1.5, 0.0), 2),
    (1.5, 3),
    (3.0, 3),
    (np.nextafter(4.0, 0.0), 3),
    (4.0, 4),
    (6.0, 4),
    (np.nextafter(7.0, 0.0), 4),
    (7.0, 5),
    (1e9, 5),
]


@pytest.mark.parametrize("name", ["road1", "road2", "road3"])
@pytest.mark.parametrize(("y", "zone"), ZONE_PROBES)
def test_roads_give_exact_zone_values(name: str, y: float, zone: int) -> None:
    expected = {
        "road1": (1.0, 1.0, 1.0, 1.0, 1.0),
        "road2": (1.0, 0.6, 1.0, 0.6, 1.0),
        "road3": (0.6, 1.0, 0.6, 1.0, 0.6),
    }[name]
    field = antislip.road(name)
    for x in (-50.0, 0.0, 3.3, 1e6):
        assert field(x, y) == expected[zone - 1]
        assert field.gradient(x, y) == (0.0, 0.0)


def test_zone_table_is_the_papers() -> None:
    assert FIVE_BAND_EDGES == (0.0, 1.5, 4.0, 7.0)
    assert ROAD_ZONE_VALUES["road2"] == (1.0, 0.6, 1.0, 0.6, 1.0)
    assert ROAD_ZONE_VALUES["road3"] == (0.6, 1.0, 0.6, 1.0, 0.6)


@SETTINGS
@given(xs, st.floats(min_value=-100, max_value=100))
def test_road_values_everywhere(x: float, y: float) -> None:
    zone = 1 if y < 0 else 2 if y < 1.5 else 3 if y < 4 else 4 if y < 7 else 5
    for name, vals in ROAD_ZONE_VALUES.items():
        assert antislip.road(name)(x, y) == vals[zone - 1]


def test_parse_road() -> None:
    assert parse_road("constant:0.35")(12.0, -4.0) == 0.35
    assert parse_road("road3")(0.0, 0.0) == 1.0


def test_rectangle_is_half_open() -> None:
    f = AntiSlipField(default=0.9, rectangles=(Rectangle(0.0, 1.0, 2.0, 3.0, 0.4),))
    assert f(0.0, 2.0) == 0.4  # lower-left corner is inside
    assert f(0.5, 2.5) == 0.4
    assert f(1.0, 2.5) == 0.9  # x_max excluded
    assert f(0.5, 3.0) == 0.9  # y_max excluded
    assert f(np.nextafter(1.0, 0.0), np.nextafter(3.0, 0.0)) == 0.4
    assert f(np.nextafter(0.0, -1.0), 2.5) == 0.9


def test_later_zone_wins_and_polygons_come_after_rectangles() -> None:
    tri = Polygon(((0.0, 0.0), (4.0, 0.0), (0.0, 4.0)), 0.3)
    f = AntiSlipField(
        default=1.0,
        rectangles=(Rectangle(0, 2, 0, 2, 0.5), Rectangle(1, 3, 1, 3, 0.7)),
        polygons=(tri,),
    )
    assert f(0.5, 3.7) == 1.0  # outside every zone
    assert f(1.5, 1.5) == 0.3  # in both rectangles and in the triangle: the polygon wins
    assert f(2.5, 2.5) == 0.7  # second rectangle, outside the triangle
    g = AntiSlipField(rectangles=(Rectangle(0, 2, 0, 2, 0.5), Rectangle(1, 3, 1, 3, 0.7)))
    assert g(1.5, 1.5) == 0.7
    h = AntiSlipField(rectangles=(Rectangle(1, 3, 1, 3, 0.7), Rectangle(0, 2, 0, 2, 0.5)))
    assert h(1.5, 1.5) == 0.5
    # of two polygons, the later wins
    sq = Polygon(((1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0)), 0.2)
    assert AntiSlipField(polygons=(tri, sq))(1.5, 1.2) == 0.2
    assert AntiSlipField(polygons=(sq, tri))(1.5, 1.2) == 0.3


def test_polygon_even_odd_and_concave() -> None:
    # A "U" shape: the notch (1.5, 2.5) is outside, the arms inside.
    u_shape = Polygon(
        (
            (0.0, 0.0),
            (3.0, 0.0),
            (3.0, 3.0),
            (2.0, 3.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 3.0),
            (0.0, 3.0),
        ),
        0.25,
    )
    f = AntiSlipField(default=0.8, polygons=(u_shape,))
    assert f(0.5, 2.5) == 0.25
    assert f(2.5, 2.5) == 0.25
    assert f(1.5, 0.5) == 0.25
    assert f(1.5, 2.5) == 0.8
    assert f(-0.1, 1.0) == 0.8
    assert f(3.1, 1.0) == 0.8


def test_five_band_field_custom_values() -> None:
    f = five_band_field((0.1, 0.2, 0.3), edges=(-1.0, 1.0))
    assert (f(0, -2.0), f(0, -1.0), f(0, 0.0), f(0, 1.0)) == (0.1, 0.2, 0.2, 0.3)


# --- smoothing ------------------------------------------------------------------------------

SMOOTH_FIELDS = {
    "road2": antislip.road("road2", smoothing=0.5),
    "road3": antislip.road("road3", smoothing=0.5),
    "rects": AntiSlipField(
        default=0.9,
        rectangles=(Rectangle(-1.0, 2.0, -1.0, 1.0, 0.3), Rectangle(0.5, 3.0, 0.0, 2.5, 0.6)),
        smoothing=0.6,
    ),
}


@pytest.mark.parametrize("name", sorted(SMOOTH_FIELDS))
def test_smoothed_field_is_continuous_with_continuous_gradient(name: str) -> None:
    f = SMOOTH_FIELDS[name]
    h = 1e-4
    for x0, ang in [(0.7, 1.3), (-0.4, 0.4), (1.9, 1.5707963)]:
        t = np.arange(-2.0, 9.0, h)
        px, py = x0 + t * np.cos(ang), t * np.sin(ang)
        vals = np.array([f(a, b) for a, b in zip(px, py, strict=True)])
        grads = np.array([f.gradient(a, b) for a, b in zip(px, py, strict=True)])
        dirg = grads @ [np.cos(ang), np.sin(ang)]
        # Lipschitz bound of the blend: |drho| <= max|grad| h; a jump of 0.1 would fail it.
        assert np.abs(np.diff(vals)).max() <= 1.01 * np.abs(dirg).max() * h + 1e-12
        # Gradient continuity: second derivative of the blend <= 6 |drho| / w^2 per edge pair.
        assert np.abs(np.diff(dirg)).max() <= 40.0 * h
        assert np.all((vals > 0.0) & (vals <= 1.0))


def test_smoothing_keeps_zone_interiors_exact() -> None:
    f = antislip.road("road2", smoothing=0.5)
    # Blend bands are +-0.25 m around each edge.
    for y, rho in [
        (-0.3, 1.0),
        (0.3, 0.6),
        (1.2, 0.6),
        (1.8, 1.0),
        (3.7, 1.0),
        (4.3, 0.6),
        (7.3, 1.0),
    ]:
        assert f(5.0, y) == rho
        assert f.gradient(5.0, y) == (0.0, 0.0)
    assert 0.6 < f(0.0, 0.0) < 1.0 and f.gradient(0.0, 0.0)[1] < 0.0


def test_smoothing_of_polygons_is_refused() -> None:
    with pytest.raises(ValueError, match="polygons"):
        AntiSlipField(polygons=(Polygon(((0, 0), (1, 0), (0, 1)), 0.5),), smoothing=0.1)


# --- analytic derivatives against finite differences ----------------------------------------


@SETTINGS
@given(st.sampled_from(sorted(SMOOTH_FIELDS)), st.floats(-3, 4), st.floats(-2, 9))
def test_field_gradient_matches_finite_differences(name: str, x: float, y: float) -> None:
    f = SMOOTH_FIELDS[name]
    e = 1e-6
    fd = ((f(x + e, y) - f(x - e, y)) / (2 * e), (f(x, y + e) - f(x, y - e)) / (2 * e))
    # Central differences: O(e^2 f''') in the smooth parts; at the ends of a blend band
    # f'' jumps (|jump| <= 6 drho/w^2 ~ 10 /m^2) and the error is O(e |jump|) ~ 1e-5;
    # rounding adds ~1e-16/e = 1e-10.
    assert_allclose(f.gradient(x, y), fd, rtol=0, atol=2e-5)


@SETTINGS
@given(
    st.sampled_from(sorted(SMOOTH_FIELDS)),
    st.floats(-2, 3),
    st.floats(-1.5, 8.5),
    st.floats(-4, 4),
    st.floats(-3, 3),
    st.floats(-3, 3),
)
def test_rate_terms_match_finite_differences(
    name: str, x: float, y: float, th: float, v: float, w: float
) -> None:
    arrays = SMOOTH_FIELDS[name].arrays
    _, _, dil, dir_ = anti_slip_factors(x, y, th, v, w, P, arrays)
    q_dot = np.array([v * np.cos(th), v * np.sin(th), w])

    def inv_rho(t: float) -> np.ndarray:
        q = np.array([x, y, th]) + t * q_dot  # the posture a moment along the motion
        rl, rr, _, _ = anti_slip_factors(q[0], q[1], q[2], v, w, P, arrays)
        return np.array([1.0 / rl, 1.0 / rr])

    e = 1e-7
    fd = (inv_rho(e) - inv_rho(-e)) / (2 * e)
    # Where f'' of the blend jumps (ends of a blend band) the central difference errs by
    # O(e |jump|): |jump of d2(1/rho)/dt2| <= 10 /m^2 * (3.8 m/s)^2 * 1/rho^2 (<= 11) ~ 2e3,
    # so ~2e-4 at e = 1e-7; rounding adds ~1e-8. Elsewhere the agreement is ~1e-9.
    assert_allclose([dil, dir_], fd, rtol=0, atol=2e-4)


def test_rate_terms_vanish_on_hard_edges() -> None:
    # reading-decisions.md: at hard zone boundaries the d/dt(1/rho) impulses are dropped.
    arrays = antislip.road("road2").arrays
    for y in (-0.265, 0.0, 1.5, 1.5 - 0.265):
        rl, rr, dil, dir_ = anti_slip_factors(0.0, y, 1.2, 1.0, 0.5, P, arrays)
        assert dil == 0.0 and dir_ == 0.0


@pytest.mark.parametrize("name", ["road2", "road3"])
def test_smoothed_band_edges_blend_between_their_two_neighbours(name: str) -> None:
    # Each band edge is blended once, so the field is the midpoint of the two zone values
    # exactly on the edge and the zone value itself half a blend width away.
    from antislip.model.roads import FIVE_BAND_EDGES, ROAD_ZONE_VALUES

    width = 0.4
    f = antislip.road(name, smoothing=width)
    values = ROAD_ZONE_VALUES[name]
    for k, e in enumerate(FIVE_BAND_EDGES):
        below, above = values[k], values[k + 1]
        assert f(3.0, e) == pytest.approx(0.5 * (below + above), abs=1e-15)
        assert f(3.0, e - width / 2) == below
        assert f(3.0, e + width / 2) == above

"""The hard-edged field's fast RK stage against the general one (same numbers, bit for bit).

``antislip.model.integrate._hard_stage`` is what ``plant_step`` runs on a road with hard zone
edges; ``state_derivative`` is the general right-hand side of eq. (4) (any road). They must
agree exactly, whether the rho-only terms are computed afresh or reused from a stage that
read the same rho; and ``hard_field_value`` must give ``field_value``'s rho.
"""

from __future__ import annotations

import numpy as np
import pytest

from antislip.model.integrate import _hard_stage, _rho_terms, state_derivative
from antislip.model.params import VehicleParams
from antislip.model.roads import (
    AntiSlipField,
    Polygon,
    Rectangle,
    constant_field,
    field_value,
    hard_field_value,
    road,
)

NAN9 = (np.nan,) * 9

ROADS = {
    "constant": constant_field(0.7),
    "road2": road("road2"),
    "road3": road("road3"),
    "zones": AntiSlipField(
        default=0.9,
        rectangles=(Rectangle(-1.0, 2.0, -1.0, 3.0, 0.5), Rectangle(0.0, 1.0, 0.0, 1.0, 0.2)),
        polygons=(
            Polygon(((0.0, 0.0), (3.0, 0.0), (3.0, 3.0)), 0.3),
            Polygon(((1.0, -1.0), (4.0, 0.0), (2.0, 5.0)), 0.8),
        ),
    ),
}


def _params(caps: bool, friction: bool) -> np.ndarray:
    p = VehicleParams().packed()
    if caps:
        p[8], p[9] = 0.45, 0.65
    if friction:
        p[7] = 0.02
    return p


@pytest.mark.parametrize("name", sorted(ROADS))
def test_hard_field_value_is_the_overlay(name: str) -> None:
    f = ROADS[name].arrays
    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-2.0, 8.0, size=(400, 2)):
        assert hard_field_value(x, y, f) == field_value(x, y, f)[0]
    # points on zone edges (half-open bounds) too
    for x, y in [(0.0, 1.5), (2.0, 4.0), (-1.0, -1.0), (1.0, 1.0), (0.0, 7.0), (3.0, 3.0)]:
        assert hard_field_value(x, y, f) == field_value(x, y, f)[0]


@pytest.mark.parametrize("name", sorted(ROADS))
@pytest.mark.parametrize("variant", [0, 1])
@pytest.mark.parametrize(("caps", "friction"), [(False, False), (True, True)])
def test_hard_stage_equals_general_stage(
    name: str, variant: int, caps: bool, friction: bool
) -> None:
    f = ROADS[name].arrays
    p = _params(caps, friction)
    pt = tuple(float(v) for v in p[:10])
    rng = np.random.default_rng(7)
    for _ in range(300):
        x, y = rng.uniform(-2.0, 8.0, size=2)
        th, v, w = rng.uniform(-3.0, 3.0), rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)
        tl, tr, hv, hw = rng.normal(0.0, 3.0, size=4)
        want = state_derivative(x, y, th, v, w, tl, tr, hv, hw, pt, variant, f)
        fresh = _hard_stage(x, y, th, v, w, tl, tr, hv, hw, pt, variant, f, np.nan, np.nan, NAN9)
        assert fresh[:5] == want
        rl, rr = fresh[5], fresh[6]
        terms = _rho_terms(rl, rr, pt, variant)
        reused = _hard_stage(x, y, th, v, w, tl, tr, hv, hw, pt, variant, f, rl, rr, terms)
        assert reused[:5] == want
        assert reused[5:7] == (rl, rr)

"""The closed tracking loop: segment order on the paper's roads, dispatch, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from antislip.plant import PlantConfig
from antislip.roads import road
from antislip.tracking import (
    LOG_COLUMNS,
    VC_DHP,
    TrackingConfig,
    VelocityControllerSpec,
    track,
)

ROAD2 = [(0.6, 1.0), (0.6, 0.6), (1.0, 1.0), (0.6, 0.6), (1.0, 1.0)]
ROAD3 = [(1.0, 0.6), (1.0, 1.0), (0.6, 0.6), (1.0, 1.0), (0.6, 0.6)]


@pytest.mark.parametrize("controller", ["fuzzy", "pi"])
@pytest.mark.parametrize(("name", "expected"), [("road2", ROAD2), ("road3", ROAD3)])
def test_segments_in_paper_order(controller: str, name: str, expected: list) -> None:
    res = track(controller, TrackingConfig(plant=PlantConfig(road=road(name))))
    # Runs under 1 s are the wheel pair straddling a zone edge on the turn.
    segs = res.segments(min_duration=1.0)
    assert [s[:2] for s in segs] == expected
    assert np.hypot(res.x[-1] - 9.0, res.y[-1] - 11.0) < 0.05  # arrived at the end


def test_log_layout_and_determinism() -> None:
    a = track("pi")
    b = track("pi")
    np.testing.assert_array_equal(a.log, b.log)
    assert a.log.shape[1] == len(LOG_COLUMNS)
    np.testing.assert_allclose(np.diff(a.time), 0.01, atol=1e-12)
    assert np.all(np.abs(a.tau_l) <= 30.0) and np.all(np.abs(a.tau_r) <= 30.0)
    assert a.path_deviation().max() < 0.05  # road 1: follows the path


def test_dhp_code_is_reserved() -> None:
    spec = VelocityControllerSpec("dhp", VC_DHP, np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="not implemented"):
        track(spec, TrackingConfig(extra_time=0.0))


def test_bad_inputs_raise() -> None:
    with pytest.raises(ValueError, match="controller code = 7"):
        VelocityControllerSpec("x", 7, np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="'lqr'"):
        track("lqr")
    with pytest.raises(ValueError, match="extra_time = -1.0"):
        TrackingConfig(extra_time=-1.0)

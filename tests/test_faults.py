"""Fault records and the compiled actuator model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from antislip.faults import Faults, actuate
from antislip.params import P_CAP_L, P_CAP_R, VehicleParams


def test_no_faults_change_nothing() -> None:
    f = Faults()
    assert not f.any
    fp = f.packed()
    for tl, tr in [(3.0, -2.0), (30.0, 29.0), (-1e-9, 0.0)]:
        assert actuate(tl, tr, fp) == (tl, tr)
    assert np.array_equal(f.noise(5), np.zeros((5, 2)))
    p = VehicleParams().packed()
    assert np.array_equal(f.plant_params_after_loss(p), p)


def test_weak_wheel_then_saturation() -> None:
    fp = Faults(weak_wheel="left", weak_factor=0.5, torque_saturation=4.0).packed()
    assert actuate(6.0, 6.0, fp) == (3.0, 4.0)  # left halved, right clipped
    assert actuate(-10.0, -1.0, fp) == (-4.0, -1.0)  # halved to -5, then clipped
    fp = Faults(weak_wheel="right", weak_factor=0.25).packed()
    assert actuate(8.0, 8.0, fp) == (8.0, 2.0)


def test_noise_is_seeded_scaled_and_continues_across_a_split() -> None:
    f = Faults(noise_v=0.1, noise_omega=0.0, noise_seed=4)
    a = f.noise(1000)
    assert np.array_equal(a, f.noise(1000))
    assert not np.array_equal(a, Faults(noise_v=0.1, noise_seed=5).noise(1000))
    assert np.all(a[:, 1] == 0.0)
    assert abs(np.std(a[:, 0]) - 0.1) < 0.01
    assert np.array_equal(np.vstack([f.noise(400), f.noise(600, k0=400)]), a)


def test_grip_loss_lowers_one_cap() -> None:
    p = VehicleParams().packed()
    q = Faults(grip_loss_wheel="right", grip_loss_time=3.0).plant_params_after_loss(p)
    assert q[P_CAP_R] == 0.2 and q[P_CAP_L] == 1.0
    assert Faults(grip_loss_wheel="right", grip_loss_time=3.0).packed()[3] == 3.0
    assert math.isinf(Faults().packed()[3])


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"noise_v": -0.1}, "noise_v = -0.1"),
        ({"noise_omega": math.nan}, "noise_omega = nan"),
        ({"torque_saturation": 0.0}, "torque_saturation = 0.0"),
        ({"weak_factor": 1.5}, "weak_factor = 1.5"),
        ({"weak_wheel": "front"}, "weak_wheel = 'front'"),
        ({"grip_loss_rho": 0.0}, "grip_loss_rho = 0.0"),
        ({"grip_loss_wheel": "both"}, "grip_loss_wheel = 'both'"),
        ({"noise_seed": 1.5}, "noise_seed = 1.5"),
    ],
)
def test_bad_faults_are_named(kwargs: dict, needle: str) -> None:
    with pytest.raises(ValueError, match=None) as info:
        Faults(**kwargs)
    assert needle in str(info.value)

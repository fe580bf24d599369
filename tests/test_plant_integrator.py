"""The RK4 plant integrator against scipy's DOP853 on the same ODE, and its bookkeeping.

The reference (``oracle_slip``) builds the reduced dynamics from the full-order matrices
(Z' M Z, ...), reads rho at every evaluation of the right-hand side, exactly as the package
does at every RK stage, and holds the torques over each sampling interval by integrating
interval by interval: both sides solve the same ODE, so the difference is integration error.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import antislip
from antislip.model import plant
from antislip.model.integrate import plant_step, simulate_open_loop
from antislip.model.params import VehicleParams
from antislip.model.roads import FIVE_BAND_EDGES
from oracle_slip import reference_trajectory, reference_trajectory_bands

T = 0.01
N = 150  # 1.5 s: long enough for the robot to cross two band edges of road 2
S0 = np.array([0.0, -0.6, 0.5, 0.8, 0.3])  # heading up the bands, turning left


def _profiles() -> dict[str, np.ndarray]:
    k = np.arange(N)
    return {
        "constant": plant.constant_torques(3.0, 2.0, N),
        "stepped": plant.stepped_torques(
            [(0.0, 4.0, 4.0), (0.5, -2.0, 3.0), (1.0, 5.0, 1.0)], N, T
        ),
        # a sine sampled once per interval and held (zero-order hold), as a controller would
        "sinusoidal": np.column_stack(
            [4.0 * np.sin(2 * np.pi * k * T / 0.8), 3.0 + 2.0 * np.cos(2 * np.pi * k * T / 0.5)]
        ),
    }


PROFILES = _profiles()


def _states(run: antislip.Trajectory) -> np.ndarray:
    return np.column_stack([run.x, run.y, run.theta, run.v, run.omega])


@pytest.mark.parametrize("variant", ["paper", "traction"])
@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_constant_rho_matches_dop853(profile: str, variant: str) -> None:
    u = PROFILES[profile]
    field = antislip.constant_field(0.6)
    ref = reference_trajectory(S0, u, T, field, variant=variant)
    run = plant.simulate(u, plant.PlantConfig(road=field, variant=variant, substeps=2), S0)
    # A smooth RHS: RK4 with h = 5 ms is 4th order; measured max error ~6e-9 (omega) over
    # 1.5 s. 1e-7 leaves a margin and still catches any wrong term (those show at >= 1e-4).
    assert_allclose(_states(run), ref, rtol=0, atol=1e-7)


def test_constant_rho_is_fourth_order() -> None:
    u = PROFILES["sinusoidal"]
    field = antislip.constant_field(0.6)
    ref = reference_trajectory(S0, u, T, field)
    errs = [
        np.abs(
            _states(plant.simulate(u, plant.PlantConfig(road=field, substeps=n), S0)) - ref
        ).max()
        for n in (1, 2)
    ]
    # Halving the sub-step divides the global error by 2^4 = 16 for RK4; allow 10 to 22.
    assert 10.0 < errs[0] / errs[1] < 22.0


@pytest.mark.parametrize("variant", ["paper", "traction"])
@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_smoothed_road2_matches_dop853(profile: str, variant: str) -> None:
    u = PROFILES[profile]
    field = antislip.road("road2", smoothing=0.5)
    ref = reference_trajectory(S0, u, T, field, variant=variant)
    run = plant.simulate(u, plant.PlantConfig(road=field, variant=variant, substeps=2), S0)
    assert run.rho_l.min() < 0.61 and run.rho_r.max() > 0.99  # the edges are really crossed
    # The smoothstep blend is only C1, and the rate terms of eq. (15) use its gradient, so the
    # RHS is merely continuous at the ends of each blend band: RK4 loses order there.
    # Measured max errors ~7e-7 in posture and v, ~4e-6 in omega; tolerances 5x that.
    assert_allclose(_states(run)[:, :4], ref[:, :4], rtol=0, atol=5e-6)
    assert_allclose(_states(run)[:, 4], ref[:, 4], rtol=0, atol=2e-5)


def test_rate_terms_are_integrated() -> None:
    # Heavy wheels make the d/dt(1/rho) terms of eq. (15) large enough to see; the integrator
    # must match the reference with them and differ clearly from the reference without them.
    params = VehicleParams(I_w=0.4)
    u = PROFILES["constant"]
    field = antislip.road("road2", smoothing=0.5)
    ref = reference_trajectory(S0, u, T, field, p=params)
    ref_no_rate = reference_trajectory(S0, u, T, field, p=params, rate_terms=False)
    run = _states(plant.simulate(u, plant.PlantConfig(params=params, road=field), S0))
    assert_allclose(run, ref, rtol=0, atol=2e-5)  # same reasoning as the smoothed-road test
    assert np.abs(run - ref_no_rate).max() > 1e-3


def test_friction_and_disturbance_match_dop853() -> None:
    cfg = plant.PlantConfig(
        params=VehicleParams(wheel_friction=0.3),
        road=antislip.road("road3", smoothing=0.5),
        disturbance=(5.0, 2.0),
        seed=7,
    )
    u = PROFILES["stepped"]
    ref = reference_trajectory(
        S0, u, T, cfg.road, p=cfg.params, disturbance=cfg.disturbance_sequence(N)
    )
    # Tolerances as for the smoothed road.
    assert_allclose(_states(plant.simulate(u, cfg, S0)), ref, rtol=0, atol=2e-5)


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_hard_road2_matches_dop853_with_edge_events(profile: str) -> None:
    u = PROFILES[profile]
    field = antislip.road("road2")
    ref = reference_trajectory_bands(S0, u, T, field, FIVE_BAND_EDGES)
    run = plant.simulate(u, plant.PlantConfig(road=field, substeps=2), S0)
    assert run.rho_l.min() == 0.6 and run.rho_r.max() == 1.0
    # Across a hard edge the RHS jumps, and the RK4 sub-step that straddles it is only first
    # order in h: error ~ h * (jump in acceleration) per crossing. Measured ~1e-4 in
    # posture and v and ~5e-4 in omega after two crossings per wheel; tolerances 5x that.
    # (The smooth cases above agree 100x better, so this is the edge, not the model.)
    assert_allclose(_states(run)[:, :4], ref[:, :4], rtol=0, atol=5e-4)
    assert_allclose(_states(run)[:, 4], ref[:, 4], rtol=0, atol=2.5e-3)


def test_plant_step_is_one_interval_of_simulate_open_loop() -> None:
    cfg = plant.PlantConfig(road=antislip.road("road2", smoothing=0.3), substeps=3)
    p = cfg.params.packed()
    u = PROFILES["sinusoidal"][:40]
    dist = np.zeros_like(u)
    states = simulate_open_loop(S0, u, dist, p, cfg.variant_code, cfg.road.arrays, T, 3)
    s = S0.copy()
    for k in range(u.shape[0]):
        plant_step(s, u[k, 0], u[k, 1], 0.0, 0.0, p, cfg.variant_code, cfg.road.arrays, T, 3)
        assert_array_equal(s, states[k + 1])
    assert_array_equal(states[0], S0)


def test_torques_are_held_over_each_interval() -> None:
    # One interval of T with 4 sub-steps equals 4 intervals of T/4 with the same torque:
    # the torque is constant (zero-order hold) within the interval.
    cfg = plant.PlantConfig(road=antislip.constant_field(0.8))
    p = cfg.params.packed()
    a = S0.copy()
    plant_step(a, 3.0, -1.0, 0.0, 0.0, p, 0, cfg.road.arrays, T, 4)
    b = S0.copy()
    for _ in range(4):
        plant_step(b, 3.0, -1.0, 0.0, 0.0, p, 0, cfg.road.arrays, T / 4, 1)
    assert_allclose(a, b, rtol=0, atol=1e-15)


def test_trajectory_record_is_consistent() -> None:
    u = PROFILES["stepped"]
    cfg = plant.PlantConfig(road=antislip.road("road2"))
    run = plant.simulate(u, cfg, S0)
    assert_allclose(run.time, np.arange(N + 1) * T, rtol=0, atol=1e-12)
    assert_array_equal(run.tau_l[:-1], u[:, 0])
    assert_array_equal(run.tau_r[-2:], [u[-1, 1], u[-1, 1]])
    # eq. (9): r rho phi' = v -/+ b omega
    p = cfg.params
    assert_allclose(p.r * run.rho_l * run.wheel_l, run.v - p.b * run.omega, rtol=1e-12, atol=1e-12)
    assert_allclose(p.r * run.rho_r * run.wheel_r, run.v + p.b * run.omega, rtol=1e-12, atol=1e-12)
    assert set(np.unique(np.concatenate([run.rho_l, run.rho_r]))) <= {0.6, 1.0}


def test_same_seed_same_run_bit_for_bit() -> None:
    def go(seed: int) -> np.ndarray:
        cfg = plant.PlantConfig(road=antislip.road("road3"), disturbance=(3.0, 1.0), seed=seed)
        return _states(plant.simulate(PROFILES["sinusoidal"], cfg, S0))

    assert_array_equal(go(11), go(11))
    assert np.abs(go(11) - go(12)).max() > 1e-6


@pytest.mark.parametrize("seed", range(5))
def test_disturbance_is_bounded_seeded_and_held(seed: int) -> None:
    cfg = plant.PlantConfig(disturbance=(2.0, 0.5), seed=seed)
    d = cfg.disturbance_sequence(2000)
    assert d.shape == (2000, 2)
    assert np.all(np.abs(d[:, 0]) <= 2.0) and np.all(np.abs(d[:, 1]) <= 0.5)
    assert np.abs(d[:, 0]).max() > 1.9  # it spans its bounds, not a tiny slice of them
    assert_array_equal(
        d, plant.PlantConfig(disturbance=(2.0, 0.5), seed=seed).disturbance_sequence(2000)
    )
    assert not np.any(plant.PlantConfig().disturbance_sequence(10))

"""The action and verification perceptrons (eqs. 24-33): outputs and every derivative.

Derivatives from the compiled kernels (``output_jacobians``) are checked against central
finite differences of the compiled forward pass, at several random points, with the action
network's output gain 30 (eq. (25)) and the verification network's linear output (gain 0,
eq. (30)). The forward pass itself is checked against the oracle's literal eqs. (26)-(27).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose

from antislip.control.networks import (
    N_IN,
    N_OUT,
    N_WEIGHTS,
    evaluate,
    init_weights,
    output_jacobians,
)
from dhp_oracle import mlp

GAINS = {"action (30 tanh)": 30.0, "verification (linear)": 0.0}
H = 1e-6


def _point(seed: int, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    w = rng.uniform(-scale, scale, N_WEIGHTS)
    r = np.array(
        [rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-2, 2), rng.uniform(-2, 2)]
    )
    return w, r


def _central(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, n_out: int) -> np.ndarray:
    jac = np.empty((n_out, x.size))
    for k in range(x.size):
        xp = x.copy()
        xm = x.copy()
        xp[k] += H
        xm[k] -= H
        jac[:, k] = (f(xp) - f(xm)) / (2 * H)
    return jac


def _of_weights(r: np.ndarray, gain: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda w: evaluate(w, r, gain)


def _of_inputs(w: np.ndarray, gain: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda r: evaluate(w, r, gain)


@pytest.mark.parametrize("gain", GAINS.values(), ids=GAINS.keys())
@pytest.mark.parametrize("seed", range(6))
def test_weight_jacobian_matches_central_differences(gain: float, seed: int) -> None:
    # scale 1 puts hidden and output units well into the nonlinear part of tanh
    w, r = _point(seed, scale=1.0)
    jw, _ = output_jacobians(w, r, gain)
    fd = _central(_of_weights(r, gain), w, N_OUT)
    assert jw.shape == (N_OUT, N_WEIGHTS)
    assert_allclose(jw, fd, rtol=1e-6, atol=1e-7 * max(1.0, gain))


@pytest.mark.parametrize("gain", GAINS.values(), ids=GAINS.keys())
@pytest.mark.parametrize("seed", range(6))
def test_input_jacobian_matches_central_differences(gain: float, seed: int) -> None:
    w, r = _point(100 + seed, scale=1.0)
    _, jr = output_jacobians(w, r, gain)
    fd = _central(_of_inputs(w, gain), r, N_OUT)
    assert jr.shape == (N_OUT, N_IN)
    assert_allclose(jr, fd, rtol=1e-6, atol=1e-7 * max(1.0, gain))


def test_jacobians_at_the_initial_weight_scale() -> None:
    # Simulation 1 starts with weights in [-0.1, 0.1]: small derivatives, checked absolutely
    for seed in range(4):
        w, r = _point(200 + seed, scale=0.1)
        for gain in GAINS.values():
            jw, jr = output_jacobians(w, r, gain)
            assert_allclose(jw, _central(_of_weights(r, gain), w, N_OUT), atol=1e-8)
            assert_allclose(jr, _central(_of_inputs(w, gain), r, N_OUT), atol=1e-8)


@pytest.mark.parametrize("gain", GAINS.values(), ids=GAINS.keys())
def test_forward_is_eqs_26_27_with_the_documented_layout(gain: float) -> None:
    for seed in range(5):
        w, r = _point(300 + seed, scale=1.0)
        assert_allclose(evaluate(w, r, gain), mlp(w, r, gain), rtol=1e-14, atol=1e-14)


def test_action_output_is_bounded_by_the_gain() -> None:
    rng = np.random.default_rng(5)
    w = rng.uniform(-20, 20, N_WEIGHTS)  # saturates the output units
    y = evaluate(w, np.array([3.0, -2.0, 1.0, 0.5]), 30.0)
    assert np.all(np.abs(y) <= 30.0)
    assert np.max(np.abs(y)) > 29.0


def test_linear_output_is_affine_in_the_output_layer() -> None:
    # eq. (32): lambda = W2 T + B2, so doubling W2 and B2 doubles lambda
    w, r = _point(7)
    w2 = w.copy()
    w2[15:] *= 2.0
    assert_allclose(evaluate(w2, r, 0.0), 2.0 * evaluate(w, r, 0.0), rtol=1e-14)


def test_init_weights_are_uniform_in_range_and_seeded() -> None:
    a = init_weights(np.random.default_rng(3))
    b = init_weights(np.random.default_rng(3))
    assert a.shape == (N_WEIGHTS,)
    assert np.array_equal(a, b)
    assert np.all(np.abs(a) <= 0.1)
    many = init_weights(np.random.default_rng(4), scale=0.1)
    assert not np.array_equal(a, many)

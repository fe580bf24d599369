"""The 4-3-2 multi-layer perceptrons of the action and verification networks (eqs. 24-33).

A network's weights are one flat float64 vector of ``N_WEIGHTS`` entries:

    w[0:12]  = W1 (3 x 4, row-major)   hidden weights, net_j1 = sum_k W1[j, k] r_k + B1[j]
    w[12:15] = B1 (3)                  hidden biases
    w[15:21] = W2 (2 x 3, row-major)   output weights, net_i2 = sum_j W2[i, j] T_j + B2[i]
    w[21:23] = B2 (2)                  output biases

Hidden units are tanh (eqs. (25)/(30), f1). Outputs are ``gain * tanh(net)`` for the action
network (eq. (25), f2 with gain 30: wheel torques in N m) and linear for the verification and
critic networks (eq. (30), f2(x) = x). ``gain = 0`` selects the linear output here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_IN = 4
N_HIDDEN = 3
N_OUT = 2
OFF_W1 = 0
OFF_B1 = N_HIDDEN * N_IN
OFF_W2 = OFF_B1 + N_HIDDEN
OFF_B2 = OFF_W2 + N_OUT * N_HIDDEN
N_WEIGHTS = OFF_B2 + N_OUT


def init_weights(rng: np.random.Generator, scale: float = 0.1) -> np.ndarray:
    """Weights uniform in [-scale, scale] (Simulation 1 uses 0.1)."""
    return rng.uniform(-scale, scale, N_WEIGHTS)


@njit(cache=True)
def forward(
    w: np.ndarray, r0: float, r1: float, r2: float, r3: float, gain: float, hidden: np.ndarray
) -> tuple[float, float, float, float]:
    """Evaluate the network at r = (r0, r1, r2, r3), eqs. (26)-(27) or (31)-(32).

    Fills ``hidden`` (3) with the hidden activations T_j and returns (y1, y2, g1, g2), where
    y are the outputs and g = dy_i/dnet_i2 (``gain (1 - tanh^2)``, or 1 when linear).
    """
    for j in range(N_HIDDEN):
        o = OFF_W1 + j * N_IN
        net = w[o] * r0 + w[o + 1] * r1 + w[o + 2] * r2 + w[o + 3] * r3 + w[OFF_B1 + j]
        hidden[j] = np.tanh(net)
    return output_layer(w, gain, hidden)


@njit(cache=True)
def output_layer(
    w: np.ndarray, gain: float, hidden: np.ndarray
) -> tuple[float, float, float, float]:
    """The output layer at the hidden activations ``hidden`` (3), eq. (27) or (32): (y1, y2,
    g1, g2) as [`forward`][] returns them (every network with this weight layout shares it)."""
    net1 = w[OFF_W2] * hidden[0] + w[OFF_W2 + 1] * hidden[1] + w[OFF_W2 + 2] * hidden[2]
    net1 += w[OFF_B2]
    net2 = w[OFF_W2 + 3] * hidden[0] + w[OFF_W2 + 4] * hidden[1] + w[OFF_W2 + 5] * hidden[2]
    net2 += w[OFF_B2 + 1]
    if gain == 0.0:
        return net1, net2, 1.0, 1.0
    t1 = np.tanh(net1)
    t2 = np.tanh(net2)
    return gain * t1, gain * t2, gain * (1.0 - t1 * t1), gain * (1.0 - t2 * t2)


@njit(cache=True)
def input_jacobian(
    w: np.ndarray, hidden: np.ndarray, g1: float, g2: float, k: int
) -> tuple[float, float]:
    """(dy1/dr_k, dy2/dr_k) at the point of the last [`forward`][] (its hidden, g)."""
    d1 = 0.0
    d2 = 0.0
    for j in range(N_HIDDEN):
        s = (1.0 - hidden[j] * hidden[j]) * w[OFF_W1 + j * N_IN + k]
        d1 += w[OFF_W2 + j] * s
        d2 += w[OFF_W2 + N_HIDDEN + j] * s
    return g1 * d1, g2 * d2


@njit(cache=True)
def weight_gradient(
    w: np.ndarray,
    r0: float,
    r1: float,
    r2: float,
    r3: float,
    hidden: np.ndarray,
    e1: float,
    e2: float,
    out: np.ndarray,
) -> None:
    """Backpropagation: ``out = sum_i e_i d y_i / d w`` (a vector-Jacobian product).

    ``hidden`` must hold the activations of [`forward`][] at the same r, and ``e_i`` must
    already include the output slopes g_i (pass e_i = delta_i * g_i).
    """
    for i in range(N_OUT):
        ei = e1 if i == 0 else e2
        o = OFF_W2 + i * N_HIDDEN
        for j in range(N_HIDDEN):
            out[o + j] = ei * hidden[j]
        out[OFF_B2 + i] = ei
    for j in range(N_HIDDEN):
        back = (e1 * w[OFF_W2 + j] + e2 * w[OFF_W2 + N_HIDDEN + j]) * (1.0 - hidden[j] * hidden[j])
        o = OFF_W1 + j * N_IN
        out[o] = back * r0
        out[o + 1] = back * r1
        out[o + 2] = back * r2
        out[o + 3] = back * r3
        out[OFF_B1 + j] = back


def evaluate(w: np.ndarray, r: np.ndarray, gain: float) -> np.ndarray:
    """Outputs of the network at the 4 inputs ``r`` (Python convenience)."""
    hidden = np.empty(N_HIDDEN)
    r0, r1, r2, r3 = (float(x) for x in r)
    y1, y2, _, _ = forward(np.asarray(w, dtype=np.float64), r0, r1, r2, r3, gain, hidden)
    return np.array([y1, y2])


def output_jacobians(w: np.ndarray, r: np.ndarray, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """(dy/dw of shape (2, 23), dy/dr of shape (2, 4)) from the compiled kernels."""
    w = np.asarray(w, dtype=np.float64)
    r0, r1, r2, r3 = (float(x) for x in r)
    hidden = np.empty(N_HIDDEN)
    _, _, g1, g2 = forward(w, r0, r1, r2, r3, gain, hidden)
    jw = np.empty((2, N_WEIGHTS))
    weight_gradient(w, r0, r1, r2, r3, hidden, g1, 0.0, jw[0])
    weight_gradient(w, r0, r1, r2, r3, hidden, 0.0, g2, jw[1])
    jr = np.empty((2, N_IN))
    for k in range(N_IN):
        jr[:, k] = input_jacobian(w, hidden, g1, g2, k)
    return jw, jr

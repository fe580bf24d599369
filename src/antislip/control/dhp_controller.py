"""The DHP adaptive critic velocity controller as a Python object (either preset).

Its settings are [`antislip.control.dhp_settings`][]; its state is checked, and its weights
files written and read, by [`antislip.control.weights_file`][] (both re-exported here).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.baselines import PI_T, PI_TAU_MAX
from antislip.control.dhp import (
    C_MODEL,
    C_PERIOD,
    MODEL_FIXED,
    MODEL_RLS,
    N_CONFIG,
    N_STATE,
    S_COV,
    S_K,
    S_THETA,
    S_WA,
    S_WC,
    S_WV,
    dhp_step,
)
from antislip.control.dhp_deploy import (
    BASE_NONE,
    BASE_PI,
    BASE_TRACTION,
    INPUTS_ERROR,
    INPUTS_RAW,
    N_DEPLOY_CONFIG,
    N_DEPLOY_STATE,
    P_BASE,
    P_BASE_PARAMS,
    P_INPUTS,
    P_NORMALIZED,
    S_BASE,
    S_FROZEN,
    S_FROZEN_AT,
    deploy_step,
)
from antislip.control.dhp_settings import (
    CHOICES,
    DEPLOY_ENTRIES,
    DEPLOY_FIELDS,
    DEPLOY_SETTINGS,
    MODELS,
    PAPER_ENTRIES,
    PRESETS,
    SETTING_RANGES,
    DHPSettings,
    base_designs,
    state_size,
)
from antislip.control.dhp_slip import (
    N_EXTRA,
    N_PER_WHEEL,
    N_SLIP_CONFIG,
    N_SLIP_STATE,
    Q_FLOOR,
    Q_KS,
    Q_WHEEL_MODEL,
    Q_WS,
    T_LEFT,
    T_XA,
    T_XC,
    T_XV,
    W_BETA,
    W_SOPT,
    slip_step,
)
from antislip.control.networks import N_WEIGHTS, OFF_W2
from antislip.control.slip_regulator import REFERENCE_SURFACES
from antislip.control.traction import (
    N_TRACTION_STATE,
    traction_initial_state,
)
from antislip.control.vehicle_model import N_THETA, nominal_theta
from antislip.control.weights_file import (
    NETWORK_SHAPES,
    STATE_BOUND,
    WEIGHTS_FORMAT,
    WEIGHTS_VERSION,
    check_state,
    checksum,
    parse_weights,
    read_bounded,
    read_weights_bytes,
)
from antislip.errors import AntislipInputError
from antislip.io import write_npz
from antislip.model.params import VehicleParams
from antislip.model.surfaces import optimal_slip
from antislip.names import DHP_DEPLOY_CODE


def initial_state(settings: DHPSettings, params: VehicleParams, T: float, seed: int) -> np.ndarray:
    """A fresh controller state: weights uniform in [-s, s] from ``seed``, the nominal model.

    The action and verification weights are drawn from one ``np.random.Generator`` seeded
    with ``SeedSequence(seed)`` (action first); the critic starts as a copy of the
    verification network (it is one, refreshed every ``copy_period`` steps). A deploy
    critic over a baseline starts with the action network's output weights and biases at
    zero, so that it starts as its baseline.
    """
    rng = np.random.default_rng(np.random.SeedSequence(_validate.seed("seed", seed)))
    st = np.zeros(state_size(settings))
    s = settings.init_scale
    st[S_WA : S_WA + N_WEIGHTS] = rng.uniform(-s, s, N_WEIGHTS)
    st[S_WV : S_WV + N_WEIGHTS] = rng.uniform(-s, s, N_WEIGHTS)
    st[S_WC : S_WC + N_WEIGHTS] = st[S_WV : S_WV + N_WEIGHTS]
    st[S_THETA : S_THETA + 2 * N_THETA] = nominal_theta(params, T).ravel()
    cov = np.zeros((2, N_THETA, N_THETA))
    cov[:] = np.eye(N_THETA) * settings.cov_init
    st[S_COV : S_COV + cov.size] = cov.ravel()
    if settings.preset == "deploy":
        pi, _ = base_designs(settings)
        st[S_BASE : S_BASE + N_TRACTION_STATE] = traction_initial_state(pi.tau_max)
        if settings.base != "none":  # a correction starts at none: the output layer at 0
            st[S_WA + OFF_W2 : S_WA + N_WEIGHTS] = 0.0
    if settings.wheels == "slip":  # nothing limited before the road is known
        prior = max(optimal_slip(c.c1, c.c2, c.c3, 0.95) for c in REFERENCE_SURFACES)
        for i in range(2):
            st[T_LEFT + i * N_PER_WHEEL + W_SOPT] = prior
            st[T_LEFT + i * N_PER_WHEEL + W_BETA] = 1.0
        st[T_XA : T_XA + N_EXTRA] = rng.uniform(-s, s, N_EXTRA)  # the slip inputs' weights
        st[T_XV : T_XV + N_EXTRA] = rng.uniform(-s, s, N_EXTRA)
        st[T_XC : T_XC + N_EXTRA] = st[T_XV : T_XV + N_EXTRA]
    return st


class DHPController:
    """The adaptive critic anti-slip velocity controller, driven one sampling instant at a time.

    Parameters
    ----------
    settings : DHPSettings, optional
        Learning settings (Simulation 1 defaults).
    params : VehicleParams, optional
        The robot the internal no-slip model describes (Table 1 by default).
    T : float
        Sampling interval [s].
    seed : int
        Seed of the initial weights.

    Examples
    --------
    >>> ctrl = DHPController(seed=1)
    >>> tau_l, tau_r = ctrl.step(v=0.0, omega=0.0, v_d=0.5, omega_d=0.0)
    """

    def __init__(
        self,
        settings: DHPSettings | None = None,
        params: VehicleParams | None = None,
        T: float = 0.01,
        seed: int = 0,
        *,
        state: np.ndarray | None = None,
    ) -> None:
        self.settings = settings or DHPSettings()
        self.params = params or VehicleParams()
        self.T = _validate.in_range("T", T, *_validate.T_RANGE, unit="s")
        self.seed = _validate.seed("seed", seed)
        self._cfg = self.settings.packed(self.params, self.T)
        self._diag = np.zeros(4)
        if state is None:
            self.state = initial_state(self.settings, self.params, self.T, self.seed)
        else:
            self.state = check_state(state, "controller state", state_size(self.settings))
        self._state0 = self.state.copy()

    def reset(self) -> None:
        """Return to the weights (and model) the controller was created or loaded with."""
        self.state = self._state0.copy()
        self._diag[:] = 0.0

    # -- stepping ---------------------------------------------------------------------------
    def step(
        self,
        v: float,
        omega: float,
        v_d: float,
        omega_d: float,
        learn: bool = True,
        wl: float = math.nan,
        wr: float = math.nan,
    ) -> tuple[float, float]:
        """Torques (tau_l, tau_r) [N m] for measured (v, omega) and commanded (v_d, omega_d).

        With ``learn`` the networks (and the on-line model) are updated at this instant.
        ``wl``, ``wr`` are the wheel encoders' spin speeds [rad/s]: read only by the deploy
        preset with the traction-control baseline ([`measures_wheels`][]), which needs them.
        """
        if not math.isfinite(v + omega + v_d + omega_d):
            raise AntislipInputError(
                f"non-finite input: v={v}, omega={omega}, v_d={v_d}, omega_d={omega_d}"
            )
        if self.settings.preset == "deploy":
            if self.measures_wheels and not math.isfinite(wl + wr):
                raise AntislipInputError(
                    f"this controller reads the wheel encoders: wl={wl}, wr={wr} must be finite"
                )
            kernel = slip_step if self.settings.wheels == "slip" else deploy_step
            return kernel(self.state, self._cfg, v, omega, v_d, omega_d, wl, wr, learn, self._diag)
        tl, tr = dhp_step(self.state, self._cfg, v, omega, v_d, omega_d, learn, self._diag)
        return tl, tr

    @property
    def packed(self) -> np.ndarray:
        """The config vector the compiled kernel takes (copy)."""
        return self._cfg.copy()

    @property
    def measures_wheels(self) -> bool:
        """Whether the controller reads the wheel encoders (deploy with traction control, or
        the slip-aware critic)."""
        st = self.settings
        return st.preset == "deploy" and (st.base == "traction" or st.wheels == "slip")

    @property
    def utility(self) -> float:
        """U(t) of eq. (22) at the last step."""
        return float(self._diag[0])

    @property
    def steps(self) -> int:
        """Number of learning steps taken so far."""
        return int(self.state[S_K])

    @property
    def action_weights(self) -> np.ndarray:
        """The 23 action-network weights (copy)."""
        return self.state[S_WA : S_WA + N_WEIGHTS].copy()

    @property
    def verification_weights(self) -> np.ndarray:
        """The 23 verification-network weights (copy)."""
        return self.state[S_WV : S_WV + N_WEIGHTS].copy()

    @property
    def critic_weights(self) -> np.ndarray:
        """The 23 critic-network weights (copy)."""
        return self.state[S_WC : S_WC + N_WEIGHTS].copy()

    @property
    def model_parameters(self) -> np.ndarray:
        """The 2 x 4 vehicle-model parameters theta (copy)."""
        return self.state[S_THETA : S_THETA + 2 * N_THETA].reshape(2, N_THETA).copy()

    @property
    def model_covariance(self) -> np.ndarray:
        """The RLS covariance (2 x 4 x 4, copy)."""
        return self.state[S_COV : S_COV + 2 * N_THETA * N_THETA].reshape(2, N_THETA, N_THETA).copy()

    # -- files --------------------------------------------------------------------------------
    def _meta(self) -> str:
        return json.dumps(
            {
                "settings": self.settings.to_dict(),
                "vehicle": self.params.to_dict(),
                "T": self.T,
                "seed": self.seed,
                "state_size": state_size(self.settings),
                "network_shapes": NETWORK_SHAPES,
            },
            sort_keys=True,
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write all weights, model parameters and settings to an npz file (atomic, no pickle)."""
        meta = self._meta()
        return write_npz(
            path,
            {
                "format": np.array(WEIGHTS_FORMAT),
                "version": np.array(WEIGHTS_VERSION),
                "meta": np.array(meta),
                "state": self.state,
                "checksum": np.array(checksum(self.state, meta)),
            },
        )

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], params: VehicleParams | None = None
    ) -> DHPController:
        """Read a weights file written by [`save`][] (see [`read_weights_bytes`][]).

        ``params``, if given, must equal the vehicle the weights were learned with. Raises
        `AntislipInputError` with one line for a missing, oversized,
        truncated, tampered, wrong-version, wrong-shape, out-of-range or wrong-vehicle file.
        """
        got = parse_weights(read_bounded(path), path)
        ctrl = cls(got.settings, got.vehicle, got.T, got.seed, state=got.state)
        if params is not None and params != ctrl.params:
            diff = [k for k, v in params.to_dict().items() if ctrl.params.to_dict()[k] != v]
            raise AntislipInputError(
                f"{path}: weights were learned for another vehicle (differs in {', '.join(diff)})"
            )
        return ctrl


def check_packed(cfg: np.ndarray, state: np.ndarray, code: int | None = None) -> None:
    """Raise unless ``cfg`` is a packing of valid [`DHPSettings`][] and ``state`` passes
    [`check_state`][] (a copy period of 0 would divide by zero inside a kernel).

    A config of ``N_DEPLOY_CONFIG`` entries is the deploy kernel's: its switches must hold
    allowed values, its baseline a positive torque limit and sampling interval, and the state
    must have ``N_DEPLOY_STATE`` entries. With ``code`` (the dispatch code) the config must
    be the one that kernel reads: a kernel reading past the end of its arrays is not an error
    numba catches.
    """
    slip = cfg.shape == (N_SLIP_CONFIG,)
    deploy = cfg.shape == (N_DEPLOY_CONFIG,) or slip
    if not (deploy or cfg.shape == (N_CONFIG,)) or cfg[C_MODEL] not in (MODEL_FIXED, MODEL_RLS):
        raise AntislipInputError(
            f"DHP controller params: {N_CONFIG} (paper), {N_DEPLOY_CONFIG} (deploy) or "
            f"{N_SLIP_CONFIG} (slip-aware deploy) packed settings needed"
        )
    if code is not None and (code == DHP_DEPLOY_CODE) != deploy:
        want = "deploy" if code == DHP_DEPLOY_CODE else "paper"
        raise AntislipInputError(
            f"DHP controller code {code} runs the {want} kernel; its params are packed for "
            f"the {'deploy' if deploy else 'paper'} one"
        )
    p = float(cfg[C_PERIOD])
    entries = {**PAPER_ENTRIES, **(DEPLOY_ENTRIES if deploy else {})}
    values: dict[str, Any] = {k: float(cfg[i]) for k, i in entries.items()}
    if deploy:
        values["preset"] = "deploy"
        if cfg[P_INPUTS] not in (INPUTS_RAW, INPUTS_ERROR) or cfg[P_NORMALIZED] not in (0, 1):
            raise AntislipInputError("DHP controller params: bad deploy switches")
        if cfg[P_BASE] not in (BASE_NONE, BASE_PI, BASE_TRACTION):
            raise AntislipInputError("DHP controller params: bad deploy baseline")
        base = cfg[P_BASE_PARAMS:]
        if not (base[PI_TAU_MAX] > 0.0 and base[PI_T] > 0.0 and np.all(base[:4] >= 0.0)):
            raise AntislipInputError("DHP controller params: bad deploy baseline gains")
    if slip:
        values.update(wheels="slip", wheel_model=bool(cfg[Q_WHEEL_MODEL] != 0.0))
        values.update(slip_input_scale=float(cfg[Q_KS]), slip_weight=float(cfg[Q_WS]))
        values["slip_floor"] = float(cfg[Q_FLOOR])
    DHPSettings(copy_period=int(p) if p.is_integer() else p, **values)  # type: ignore[arg-type]
    size = N_SLIP_STATE if slip else (N_DEPLOY_STATE if deploy else N_STATE)
    check_state(state, "DHP controller state", size)


def guard_metrics(ctrl: DHPController) -> dict[str, int | None]:
    """``{"guard_tripped_at_step": k or None}`` for a deploy critic with a guard (the learning
    step at which a weight passed ``weight_bound`` and the learning stopped); ``{}`` else."""
    if ctrl.settings.preset != "deploy" or ctrl.settings.weight_bound == 0.0:
        return {}
    tripped = ctrl.state[S_FROZEN] != 0.0
    return {"guard_tripped_at_step": int(ctrl.state[S_FROZEN_AT]) if tripped else None}


__all__ = [
    "CHOICES",
    "DEPLOY_FIELDS",
    "DEPLOY_SETTINGS",
    "MODELS",
    "NETWORK_SHAPES",
    "PRESETS",
    "SETTING_RANGES",
    "STATE_BOUND",
    "WEIGHTS_FORMAT",
    "WEIGHTS_VERSION",
    "DHPController",
    "DHPSettings",
    "check_packed",
    "guard_metrics",
    "check_state",
    "checksum",
    "initial_state",
    "read_weights_bytes",
    "state_size",
]

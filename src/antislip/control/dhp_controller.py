"""The DHP adaptive critic velocity controller as a Python object, and its weights files."""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.dhp import (
    C_ALPHA,
    C_COV_MAX,
    C_ETA,
    C_FORGET,
    C_GAMMA,
    C_MODEL,
    C_PERIOD,
    C_SIGMA_V,
    C_SIGMA_W,
    C_TAU_MAX,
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
from antislip.control.networks import N_HIDDEN, N_IN, N_OUT, N_WEIGHTS
from antislip.control.vehicle_model import N_THETA, nominal_theta
from antislip.errors import AntislipInputError
from antislip.io import read_npz, write_npz
from antislip.model.params import VehicleParams

WEIGHTS_FORMAT = "antislip-dhp-weights"
#: Layer sizes (inputs, hidden, outputs) of the networks a weights file holds (eqs. 24-33).
NETWORK_SHAPES = {
    "action": [N_IN, N_HIDDEN, N_OUT],
    "verification": [N_IN, N_HIDDEN, N_OUT],
    "critic": [N_IN, N_HIDDEN, N_OUT],
}
WEIGHTS_VERSION = 1
MODELS = {"fixed": MODEL_FIXED, "rls": MODEL_RLS}


@dataclass(frozen=True)
class DHPSettings:
    """Settings of the adaptive critic controller (Section 3; defaults of Simulation 1).

    Parameters
    ----------
    sigma_v, sigma_omega : float
        Utility weights of eq. (22) [s^2/m^2, s^2/rad^2]; 0.25 each in Simulation 1.
    gamma : float
        Discount factor of eq. (23), in (0, 1]; 1 in Simulation 1.
    alpha : float
        Action-network learning rate of eq. (34). Not given in the paper: chosen by the study
        in ``docs/learning-rates.md``.
    eta : float
        Verification-network learning rate of eq. (37); chosen by the same study.
    copy_period : int
        The critic copies the verification weights every ``copy_period`` learning steps
        (5 in the paper, step 8).
    torque_limit : float
        Output gain of the action network, eq. (25) (30 N m): the largest torque it can give.
    model : {"fixed", "rls"}
        Vehicle model: the fixed nominal no-slip model, or the same model with on-line
        recursive-least-squares parameter update (reading-decisions.md).
    forgetting : float
        RLS forgetting factor, in (0, 1].
    cov_init, cov_max : float
        Initial RLS covariance (times identity) and the cap on its trace.
    init_scale : float
        Initial weights are uniform in [-init_scale, init_scale] (0.1 in Simulation 1).
    """

    sigma_v: float = 0.25
    sigma_omega: float = 0.25
    gamma: float = 1.0
    alpha: float = 0.1
    eta: float = 0.003
    copy_period: int = 5
    torque_limit: float = 30.0
    model: str = "fixed"
    forgetting: float = 0.999
    cov_init: float = 1e-3
    cov_max: float = 1.0
    init_scale: float = 0.1

    def __post_init__(self) -> None:
        for name in (
            "sigma_v",
            "sigma_omega",
            "alpha",
            "eta",
            "torque_limit",
            "cov_init",
            "cov_max",
        ):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))
        object.__setattr__(
            self, "init_scale", _validate.non_negative("init_scale", self.init_scale)
        )
        for name in ("gamma", "forgetting"):
            x = _validate.finite(name, getattr(self, name))
            if not 0.0 < x <= 1.0:
                raise AntislipInputError(f"{name} = {x} is outside (0, 1]")
            object.__setattr__(self, name, x)
        object.__setattr__(
            self, "copy_period", _validate.positive_int("copy_period", self.copy_period)
        )
        if self.model not in MODELS:
            raise AntislipInputError(
                f"model = {self.model!r} is not allowed; allowed: {', '.join(MODELS)}"
            )

    def packed(self) -> np.ndarray:
        """The config vector :func:`antislip.control.dhp.dhp_step` takes."""
        cfg = np.zeros(N_CONFIG)
        cfg[C_SIGMA_V] = self.sigma_v
        cfg[C_SIGMA_W] = self.sigma_omega
        cfg[C_GAMMA] = self.gamma
        cfg[C_ALPHA] = self.alpha
        cfg[C_ETA] = self.eta
        cfg[C_PERIOD] = self.copy_period
        cfg[C_TAU_MAX] = self.torque_limit
        cfg[C_MODEL] = MODELS[self.model]
        cfg[C_FORGET] = self.forgetting
        cfg[C_COV_MAX] = self.cov_max
        return cfg

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DHPSettings:
        """Build from a dict, rejecting unknown keys by name."""
        _validate.only_known_keys("DHP setting", data, (f.name for f in fields(cls)))
        return cls(**data)


def initial_state(settings: DHPSettings, params: VehicleParams, T: float, seed: int) -> np.ndarray:
    """A fresh controller state: weights uniform in [-s, s] from ``seed``, the nominal model.

    The action and verification weights are drawn from one ``np.random.Generator`` seeded
    with ``SeedSequence(seed)`` (action first); the critic starts as a copy of the
    verification network (it is one, refreshed every ``copy_period`` steps).
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    st = np.zeros(N_STATE)
    s = settings.init_scale
    st[S_WA : S_WA + N_WEIGHTS] = rng.uniform(-s, s, N_WEIGHTS)
    st[S_WV : S_WV + N_WEIGHTS] = rng.uniform(-s, s, N_WEIGHTS)
    st[S_WC : S_WC + N_WEIGHTS] = st[S_WV : S_WV + N_WEIGHTS]
    st[S_THETA : S_THETA + 2 * N_THETA] = nominal_theta(params, T).ravel()
    cov = np.zeros((2, N_THETA, N_THETA))
    cov[:] = np.eye(N_THETA) * settings.cov_init
    st[S_COV : S_COV + cov.size] = cov.ravel()
    return st


def _checksum(state: np.ndarray, meta: str) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(state, dtype="<f8").tobytes())
    h.update(meta.encode())
    return h.hexdigest()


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
        self.T = _validate.positive("T", T)
        self.seed = int(seed)
        self._cfg = self.settings.packed()
        self._diag = np.zeros(4)
        if state is None:
            self.state = initial_state(self.settings, self.params, self.T, self.seed)
        else:
            arr = np.array(state, dtype=np.float64)
            if arr.shape != (N_STATE,):
                raise AntislipInputError(
                    f"controller state has shape {arr.shape}; expected ({N_STATE},)"
                )
            self.state = arr
        self._state0 = self.state.copy()

    def reset(self) -> None:
        """Return to the weights (and model) the controller was created or loaded with."""
        self.state = self._state0.copy()
        self._diag[:] = 0.0

    # -- stepping ---------------------------------------------------------------------------
    def step(
        self, v: float, omega: float, v_d: float, omega_d: float, learn: bool = True
    ) -> tuple[float, float]:
        """Torques (tau_l, tau_r) [N m] for measured (v, omega) and commanded (v_d, omega_d).

        With ``learn`` the networks (and the on-line model) are updated at this instant.
        """
        if not math.isfinite(v + omega + v_d + omega_d):
            raise AntislipInputError(
                f"non-finite input: v={v}, omega={omega}, v_d={v_d}, omega_d={omega_d}"
            )
        tl, tr = dhp_step(self.state, self._cfg, v, omega, v_d, omega_d, learn, self._diag)
        return tl, tr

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
                "state_size": N_STATE,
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
                "checksum": np.array(_checksum(self.state, meta)),
            },
        )

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], params: VehicleParams | None = None
    ) -> DHPController:
        """Read a weights file written by :meth:`save`.

        ``params``, if given, must equal the vehicle the weights were learned with. Raises
        ``ValueError`` with one line for a missing, truncated, tampered, wrong-version,
        wrong-shape or wrong-vehicle file.
        """
        data = read_npz(path)
        for key in ("format", "version", "meta", "state", "checksum"):
            if key not in data:
                raise AntislipInputError(f"{path}: not an antislip weights file (no {key!r} entry)")
        fmt, ver = data["format"], data["version"]
        if fmt.shape != () or str(fmt) != WEIGHTS_FORMAT:
            raise AntislipInputError(f"{path}: not an antislip weights file (format entry {fmt!r})")
        if ver.shape != () or ver.dtype.kind not in "iu":
            raise AntislipInputError(f"{path}: its version entry {ver!r} is not one integer")
        version = int(ver)
        if version != WEIGHTS_VERSION:
            raise AntislipInputError(
                f"{path}: weights format version {version}; this antislip reads {WEIGHTS_VERSION}"
            )
        state = np.asarray(data["state"], dtype=np.float64)
        if state.shape != (N_STATE,):
            raise AntislipInputError(
                f"{path}: weights state has shape {state.shape}; expected ({N_STATE},)"
            )
        meta = str(data["meta"])
        if _checksum(state, meta) != str(data["checksum"]):
            raise AntislipInputError(
                f"{path}: checksum mismatch: the weights file is corrupted or was edited"
            )
        if not np.all(np.isfinite(state)):
            raise AntislipInputError(f"{path}: weights contain non-finite values")
        try:
            info = json.loads(meta)
            settings = DHPSettings.from_dict(info["settings"])
            vehicle = VehicleParams.from_dict(info["vehicle"])
            T = float(info["T"])
            seed = int(info["seed"])
            shapes = info["network_shapes"]
        except (KeyError, TypeError, ValueError, json.JSONDecodeError) as exc:
            raise AntislipInputError(
                f"{path}: unreadable settings in weights file ({exc})"
            ) from None
        if shapes != NETWORK_SHAPES:
            raise AntislipInputError(
                f"{path}: networks of shapes {shapes}; this antislip has {NETWORK_SHAPES}"
            )
        if params is not None and params != vehicle:
            diff = [k for k, v in params.to_dict().items() if vehicle.to_dict()[k] != v]
            raise AntislipInputError(
                f"{path}: weights were learned for another vehicle (differs in {', '.join(diff)})"
            )
        return cls(settings, vehicle, T, seed, state=state)

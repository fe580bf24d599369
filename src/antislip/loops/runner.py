"""Calling the loop kernel from Python: bundle the arguments, allocate the outputs, run.

:func:`closed_loop` is the one entry point for a single closed-loop run. A built-in
controller (or its :class:`~antislip.control.spec.VelocityControllerSpec`) runs inside the
compiled :func:`~antislip.loops.kernel.run_loop`; any other object with ``reset()`` and
``step(v, omega, v_d, omega_d)`` runs in the same compiled loop, which calls back into
Python for its step at every instant, with a :class:`SlowControllerWarning` saying so
(with a true class attribute ``measures_wheels`` it is called as
``step(v, omega, v_d, omega_d, wl, wr)`` with the encoders' wheel speeds [rad/s]).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from antislip import _validate
from antislip.control.baselines import fuzzy_rule_base
from antislip.control.networks import N_WEIGHTS
from antislip.control.path import PathParams
from antislip.control.posture import PostureParams, posture_rule_base
from antislip.control.spec import as_spec
from antislip.errors import AntislipInputError
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.kernel import (
    CommandArgs,
    ControllerArgs,
    FaultArgs,
    Outputs,
    PlantArgs,
    run_loop,
)
from antislip.loops.log import N_LOG, N_SUMMARY
from antislip.loops.step import STATUS_OK, VC_PYTHON, python_controller
from antislip.model.integrate import N_STATE, plant_state, state_size
from antislip.model.plant import PlantConfig


class SlowControllerWarning(UserWarning):
    """A velocity controller written in Python is called back from the compiled loop (slower)."""


@dataclass(frozen=True)
class LoopOutput:
    """What one closed-loop run produced.

    ``status`` is STATUS_OK (-1) or the absolute step at which it diverged; ``log`` holds
    the rows up to and including that step (columns :data:`antislip.loops.log.LOG_COLUMNS`,
    0 rows if not kept); ``weights`` the logged action and verification weights at
    ``weight_steps``; ``summary`` the kernel's summary vector; ``final_state`` the plant.
    """

    status: int
    steps_done: int
    log: np.ndarray
    weight_steps: np.ndarray
    weights: np.ndarray
    summary: np.ndarray
    final_state: np.ndarray


def _rows_or_none(a: np.ndarray | None, n: int | None, name: str) -> np.ndarray:
    """``a`` as an (n, 2) float array (any number of rows if ``n`` is None); none: 0 rows."""
    if a is None:
        return np.zeros((0, 2))
    arr = _validate.finite_array(name, a, (2,))
    if arr.ndim != 2 or (n is not None and arr.shape[0] != n):
        rows = "m" if n is None else str(n)
        raise AntislipInputError(f"{name} has shape {arr.shape}; expected ({rows}, 2)")
    return arr


def initial_plant_state(state0: np.ndarray | None, plant: PlantConfig) -> np.ndarray:
    """The whole plant state a run of ``plant`` starts from (a new array).

    ``state0`` is (x, y, theta, v, omega) or the variant's whole state
    (:func:`~antislip.model.integrate.state_size` entries; from five under ``tyre``: no
    side slip, rolling wheels, :func:`~antislip.model.integrate.plant_state`); None: rest
    at the origin.
    """
    n_s = state_size(plant.variant_code)
    if state0 is None:
        return np.zeros(n_s)
    s0 = _validate.finite_array("initial state", state0)
    if s0.shape not in ((N_STATE,), (n_s,)):
        sizes = f"({N_STATE},) or ({n_s},)" if n_s != N_STATE else f"({n_s},)"
        raise AntislipInputError(
            f"initial state has shape {s0.shape}; expected {sizes} for variant {plant.variant!r}"
        )
    return plant_state(s0, plant.variant_code, plant.params.packed())


def pad_rows(rows: Sequence[np.ndarray]) -> np.ndarray:
    """1-d arrays as the rows of one zero-padded 2-d array (a batch's packed inputs)."""
    width = max(r.size for r in rows)
    out = np.zeros((len(rows), width))
    for i, r in enumerate(rows):
        out[i, : r.size] = r
    return out


def batch_noise(
    faults: Sequence[Faults], steps: Sequence[int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pre-drawn noise of a batch's runs: (index, noise, encoder index, encoder noise).

    Run i's v/omega noise is ``noise[index[i], :steps[i]]`` and its encoder noise
    ``encoder[encoder_index[i], :steps[i]]`` (index -1: none), the draws a single run
    makes (:meth:`Faults.noise`, :meth:`Faults.encoder_noise`). Memory: 16 bytes a step
    for each noisy run of a chunk.
    """
    index = np.full(len(faults), -1, dtype=np.int64)
    enc_index = np.full(len(faults), -1, dtype=np.int64)
    noisy = [i for i, f in enumerate(faults) if f.noise_v > 0.0 or f.noise_omega > 0.0]
    enc = [i for i, f in enumerate(faults) if f.noise_wheel > 0.0]
    width = max([int(s) for s in steps], default=0)
    out = []
    for which, idx, draw in ((noisy, index, Faults.noise), (enc, enc_index, Faults.encoder_noise)):
        arr = np.zeros((max(len(which), 1), width if which else 0, 2))
        for j, i in enumerate(which):
            idx[i] = j
            arr[j, : steps[i]] = draw(faults[i], int(steps[i]))
        out.append(arr)
    return index, out[0], enc_index, out[1]


def closed_loop(
    controller: object,
    plant: PlantConfig,
    n: int,
    *,
    commands: np.ndarray | None = None,
    path: PathParams | None = None,
    posture: PostureParams | None = None,
    faults: Faults = NO_FAULTS,
    k0: int = 0,
    state0: np.ndarray | None = None,
    controller_state: np.ndarray | None = None,
    disturbance: np.ndarray | None = None,
    keep_log: bool = True,
    weight_decimation: int = 0,
    reference: np.ndarray | None = None,
    err_from: int = 0,
    learn: bool = True,
    noise: np.ndarray | None = None,
    encoder_noise: np.ndarray | None = None,
) -> LoopOutput:
    """Run ``n`` sampling instants of a closed loop from absolute step ``k0``.

    Parameters
    ----------
    controller : object
        A built-in controller, its spec, a name, or any :class:`VelocityController`.
    plant : PlantConfig
        Robot, slip variant, road, T, sub-steps; its seeded disturbance unless
        ``disturbance`` is given.
    n : int
        Sampling intervals to run.
    commands : numpy.ndarray, optional
        ``(n, 2)`` velocity commands (v_d [m/s], omega_d [rad/s]); without them the
        posture controller follows ``path``.
    path, posture : PathParams, PostureParams, optional
        The reference path and the fuzzy posture controller (defaults: the paper's).
    faults : Faults
        Sensor (v, omega and encoder noise), actuator and grip faults
        (:mod:`antislip.loops.faults`).
    state0 : numpy.ndarray, optional
        Initial plant state: (x, y, theta, v, omega), or the variant's whole state
        (:func:`~antislip.model.integrate.state_size` entries; under ``tyre`` five
        entries mean no side slip and rolling wheels,
        :func:`~antislip.model.integrate.plant_state`); rest at the origin by default.
    controller_state : numpy.ndarray, optional
        The compiled controller's state to advance in place (a DHPController's
        ``state`` to continue learning); a copy of the spec's ``state0`` by default.
    disturbance : numpy.ndarray, optional
        ``(n, 2)`` loads (h_v [N], h_omega [N m]) of eq. (17), held over each step.
    keep_log, weight_decimation : bool, int
        Keep the per-step log; log the DHP weights every so many absolute steps (0: no).
    reference : numpy.ndarray, optional
        ``(m, 2)`` trajectory the time-aligned distance of the summary is taken against.
    err_from : int
        First absolute step of the summary's error window.
    learn : bool
        Whether the adaptive critic learns while it drives.
    noise, encoder_noise : numpy.ndarray, optional
        ``(n, 2)`` pre-drawn noise on (v, omega) and on the encoders, in place of the draws
        of ``faults`` (a run in chunks draws each chunk's from one stream it carries on).
    """
    n = _validate.positive_int("steps", n)
    spec = as_spec(controller)
    p = plant.params.packed()
    s = initial_plant_state(state0, plant)
    plant_args = PlantArgs(
        p,
        faults.plant_params_after_loss(p),
        plant.road.arrays,
        plant.variant_code,
        plant.T,
        plant.substeps,
    )
    if commands is None:
        cmd_rows = np.zeros((0, 2))
    else:
        cmd_rows = _rows_or_none(commands, n, "commands")
    pa = (path or PathParams()).packed()
    cmd = CommandArgs(
        cmd_rows,
        commands is None,
        pa,
        (posture or PostureParams()).packed(),
        posture_rule_base().arrays,
    )
    if disturbance is not None:
        dist = _rows_or_none(disturbance, n, "disturbance")
    elif plant.disturbance != (0.0, 0.0):
        dist = plant.disturbance_sequence(k0 + n)[k0:]
    else:
        dist = np.zeros((0, 2))
    if noise is None:
        noisy = faults.noise_v > 0.0 or faults.noise_omega > 0.0
        noise = faults.noise(n, k0) if noisy else np.zeros((0, 2))
    if encoder_noise is None:
        wheel = faults.noise_wheel > 0.0
        encoder_noise = faults.encoder_noise(n, k0) if wheel else np.zeros((0, 2))
    flt = FaultArgs(
        faults.packed(),
        _rows_or_none(noise, n if noise.shape[0] else 0, "noise"),
        dist,
        _rows_or_none(encoder_noise, n if encoder_noise.shape[0] else 0, "encoder noise"),
    )
    dec = _validate.positive_int("decimation", weight_decimation) if weight_decimation else 1
    first = (k0 + dec - 1) // dec
    last = (k0 + n - 1) // dec
    n_w = max(0, last - first + 1) if weight_decimation else 0
    out = Outputs(
        np.zeros((n if keep_log else 0, N_LOG)),
        np.full((n_w, 2 * N_WEIGHTS), np.nan),
        dec,
        np.zeros(N_SUMMARY),
        np.zeros((0, 2)) if reference is None else _rows_or_none(reference, None, "reference"),
        int(err_from),
        False,
    )
    rb = fuzzy_rule_base().arrays
    if spec is not None:
        cstate = spec.state0.copy() if controller_state is None else controller_state
        ctrl = ControllerArgs(spec.code, spec.params, cstate, rb, learn)
        status = run_loop(s, k0, n, plant_args, ctrl, cmd, flt, out)
    else:
        warnings.warn(
            f"{type(controller).__name__} is a Python controller: the compiled loop calls "
            "back into Python for it at every step (slower than a built-in controller)",
            SlowControllerWarning,
            stacklevel=2,
        )
        controller.reset()  # type: ignore[attr-defined]  # as_spec checked the protocol
        with python_controller(controller) as handle:
            ctrl = ControllerArgs(VC_PYTHON, handle, np.zeros(0), rb, learn)
            status = run_loop(s, k0, n, plant_args, ctrl, cmd, flt, out)
    done = n if status == STATUS_OK else status - k0 + 1
    wsteps = np.arange(first, last + 1) * dec if n_w else np.zeros(0, dtype=np.int64)
    keep = wsteps < k0 + done
    return LoopOutput(
        status=int(status),
        steps_done=int(done),
        log=out.log[:done] if keep_log else out.log,
        weight_steps=wsteps[keep],
        weights=out.weights[keep],
        summary=out.summary,
        final_state=s,
    )


__all__ = [
    "LoopOutput",
    "SlowControllerWarning",
    "batch_noise",
    "closed_loop",
    "initial_plant_state",
    "pad_rows",
]

"""Hostile numbers: every numeric input has a physical range, named when it is refused.

Four classes of generated cases (:func:`out_of_range_cases` and the hypothesis tests):

* out-of-range values of every numeric field of the records that reach a kernel (vehicle,
  DHP settings, faults, roads, sampling, lengths, seeds): one AntislipInputError line that
  names the field and the allowed range, never another exception;
* in-range extremes driven through the kernels (open loop, learning, tracking, the parallel
  batch): the run ends "ok" or "diverged at step k", never an exception;
* runs too large to fit: refused before they start, with the figures;
* seeds at the ends of their range: distinct runs or one line.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from antislip import _validate
from antislip.app.cli import main
from antislip.control.dhp_controller import (
    DEPLOY_FIELDS,
    SETTING_RANGES,
    DHPController,
    DHPSettings,
)
from antislip.control.dhp_settings import SLIP_FIELDS
from antislip.errors import AntislipInputError
from antislip.experiments.batch import BatchRun, run_batch
from antislip.experiments.learning import run_learning, simulation1, simulation1_commands
from antislip.experiments.montecarlo import simulation1_study, simulation2_study
from antislip.experiments.tracking import TrackingConfig, track
from antislip.loops.faults import FAULT_RANGES, Faults
from antislip.model.params import VEHICLE_RANGES, VehicleParams
from antislip.model.plant import PlantConfig, simulate
from antislip.model.roads import AntiSlipField, Rectangle, constant_field, five_band_field

#: ANTISLIP_HOSTILE_SCALE=10 generates ten times as many in-range extremes (a longer hunt).
SCALE = max(1, int(os.environ.get("ANTISLIP_HOSTILE_SCALE", "1")))
NOT_NUMBERS: tuple[Any, ...] = (math.nan, math.inf, -math.inf, "1", True, None, [1.0])


def _outside(lo: float, hi: float, lo_open: bool) -> list[float]:
    """Values just outside [lo, hi] (or (lo, hi]) and far outside it."""
    vals = [hi * (1 + 1e-9) + 1e-12, 1e308, -1e308, lo - abs(lo) * 1e-9 - 1e-12]
    if lo_open:
        vals.append(lo)
    if lo > 0:
        vals.append(lo / 10.0)
        vals.append(1e-300)
    return [v for v in vals if not (lo < v <= hi if lo_open else lo <= v <= hi)]


def out_of_range_cases() -> list[tuple[str, Callable[[], object], str]]:
    """(label, call, field name the message must hold): each call must raise in one line."""
    out: list[tuple[str, Callable[[], object], str]] = []
    for name, (lo, hi, _) in VEHICLE_RANGES.items():
        for v in [*_outside(lo, hi, False), *NOT_NUMBERS]:
            out.append((f"vehicle {name}={v!r}", lambda n=name, v=v: VehicleParams(**{n: v}), name))
    for name, (lo, hi, lo_open, _) in SETTING_RANGES.items():
        for v in [*_outside(lo, hi, lo_open), *NOT_NUMBERS]:
            out.append((f"dhp {name}={v!r}", lambda n=name, v=v: DHPSettings(**{n: v}), name))
    for v in (0, -1, 10**9 + 1, 10**20, 5.0, 1e20, True, "5"):
        out.append((f"copy_period={v!r}", lambda v=v: DHPSettings(copy_period=v), "copy_period"))
    for name, (hi, _) in FAULT_RANGES.items():
        for v in [*_outside(0.0, hi, False), *NOT_NUMBERS]:
            out.append((f"faults {name}={v!r}", lambda n=name, v=v: Faults(**{n: v}), name))
    for v in (0.0, -1.0, 1.1, math.nan):
        out.append((f"weak_factor={v!r}", lambda v=v: Faults(weak_factor=v), "weak_factor"))
    for v in (0.0, -1.0, math.nan):
        out.append((f"saturation={v!r}", lambda v=v: Faults(torque_saturation=v), "saturation"))
    for v in (1e-300, 0.0, -0.5, 1.5, 5e-3, math.nan, math.inf):
        out.append((f"constant rho={v!r}", lambda v=v: constant_field(v), "rho"))
        out.append((f"zone rho={v!r}", lambda v=v: Rectangle(0, 1, 0, 1, v), "rho"))
        out.append((f"band rho={v!r}", lambda v=v: five_band_field([1, v, 1, 1, 1]), "rho"))
        out.append((f"grip rho={v!r}", lambda v=v: Faults(grip_loss_rho=v), "rho"))
    for v in (1e-6, 2.0, 1e308, math.inf):
        out.append((f"controller T={v!r}", lambda v=v: DHPController(T=v), "T"))
        out.append((f"batch T={v!r}", lambda v=v: BatchRun(_pi(), PlantConfig(T=v)), "T"))
    for v in (1001, 10**20):
        out.append(
            (
                f"batch substeps={v}",
                lambda v=v: BatchRun(_pi(), PlantConfig(substeps=v)),
                "substeps",
            )
        )
    for v in (1e308, math.inf, -1.0, 86_400.0 * 2):
        out.append((f"extra_time={v!r}", lambda v=v: TrackingConfig(extra_time=v), "extra_time"))
    for v in (10**20, 0, 1e20, 10**9 + 1):
        out.append((f"decimation={v!r}", lambda v=v: _learn(decimation=v), "decimation"))
    for v in (10**10, 0, -5, 1e4):
        out.append((f"sim1 steps={v!r}", lambda v=v: simulation1(steps=v), "steps"))
        out.append((f"batch steps={v!r}", lambda v=v: BatchRun(_pi(), steps=v), "steps"))
    for v in (-1, 2**63, 2**70, 1.5, math.inf, "3", True):
        out.append((f"seed={v!r}", lambda v=v: DHPController(seed=v), "seed"))
        out.append((f"noise_seed={v!r}", lambda v=v: Faults(noise_seed=v), "noise_seed"))
        out.append((f"sim1 study seed={v!r}", lambda v=v: simulation1_study(1, seed=v), "seed"))
        out.append((f"sim2 study seed={v!r}", lambda v=v: simulation2_study(1, seed=v), "seed"))
    for rr in ((1e-300, 1.0), (0.0, 0.5), (0.5, 1.5), (0.001, 0.2)):
        out.append((f"rho_range={rr}", lambda rr=rr: simulation2_study(1, rho_range=rr), "rho"))
    for wr in ((1.0, 1e308), (0.0, 1.0), (1.0, math.inf)):
        out.append(
            (f"width_range={wr}", lambda wr=wr: simulation2_study(1, width_range=wr), "width")
        )
    return out


def _pi() -> Any:
    from antislip.control.spec import pi_controller

    return pi_controller()


def _learn(**kw: Any) -> object:
    ctrl = DHPController(seed=0)
    return run_learning(ctrl, simulation1_commands(10), **kw)


CASES = out_of_range_cases()


@pytest.mark.parametrize(("label", "call", "field"), CASES, ids=[c[0] for c in CASES])
def test_out_of_range_values_are_refused_in_one_line(
    label: str, call: Callable[[], object], field: str
) -> None:
    with pytest.raises(AntislipInputError) as exc:
        call()
    msg = str(exc.value)
    assert "\n" not in msg and field in msg, msg


def test_the_issue_examples_name_the_allowed_range() -> None:
    with pytest.raises(AntislipInputError, match=r"rho = 1e-300 is outside \[0.01, 1\]"):
        PlantConfig(road=constant_field(1e-300))
    with pytest.raises(AntislipInputError, match=r"init_scale = 1e\+308 is outside \[0, 10\]"):
        DHPSettings(init_scale=1e308)
    with pytest.raises(AntislipInputError, match=r"decimation = .* \[1, 1000000000\]"):
        _learn(decimation=10**20)
    with pytest.raises(AntislipInputError, match=r"extra_time = 1e\+308 is outside \[0, 86400\] s"):
        TrackingConfig(extra_time=1e308)


# --- in-range extremes through the kernels ----------------------------------------------------


def _log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    if lo <= 0.0:
        return st.sampled_from([0.0, hi]) | st.floats(0.0, hi)
    return st.floats(math.log(lo), math.log(hi)).map(math.exp).map(lambda x: min(max(x, lo), hi))


def _vehicles() -> st.SearchStrategy[VehicleParams]:
    parts = {n: _log_uniform(lo, hi) for n, (lo, hi, _) in VEHICLE_RANGES.items() if n != "d"}
    parts["d"] = st.floats(-5.0, 5.0) | st.sampled_from([-5.0, 0.0, 5.0])
    return st.fixed_dictionaries(parts).map(lambda kw: VehicleParams(**kw))


_RHO = st.sampled_from([_validate.RHO_MIN, 1.0]) | _log_uniform(_validate.RHO_MIN, 1.0)
_ROADS = st.one_of(
    _RHO.map(constant_field),
    st.lists(_RHO, min_size=5, max_size=5).map(five_band_field),
    st.tuples(_RHO, _RHO, st.floats(0.0, 2.0)).map(
        lambda t: AntiSlipField(t[0], (Rectangle(-1e9, 2.0, -1.0, 1.0, t[1]),), smoothing=t[2])
    ),
)


def _settings_of(names: list[str]) -> st.SearchStrategy[dict[str, float]]:
    return st.fixed_dictionaries(
        {
            n: (_log_uniform(lo, hi) if not lo_open else _log_uniform(max(lo, hi * 1e-12), hi))
            for n, (lo, hi, lo_open, _) in SETTING_RANGES.items()
            if n in names
        }
    )


# Both presets: the paper's settings, and the deploy kernel's with every numeric switch too.
# The slip-aware critic's settings need wheels = "slip", the tyre plant and no RLS model: they
# stay at their defaults here (tests/test_dhp_slip.py drives that kernel).
_BLIND = [n for n in SETTING_RANGES if n not in SLIP_FIELDS]
_SETTINGS = st.one_of(
    _settings_of([n for n in _BLIND if n not in DEPLOY_FIELDS]).map(
        lambda kw: DHPSettings(model="rls", **kw)
    ),
    _settings_of(_BLIND).map(
        lambda kw: DHPSettings(model="rls", preset="deploy", inputs="error", **kw)
    ),
)


def _ends_ok_or_diverged(result: Any) -> None:
    assert result.status in ("ok", "diverged")
    if result.status == "diverged":
        assert result.diverged_at is not None and result.diverged_at >= 0


@settings(max_examples=60 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    vehicle=_vehicles(),
    road=_ROADS,
    T=_log_uniform(1e-3, 1.0),
    substeps=st.integers(1, 8),
    torque=st.floats(-1e4, 1e4),
)
def test_open_loop_extremes_end_ok_or_diverged(
    vehicle: VehicleParams, road: AntiSlipField, T: float, substeps: int, torque: float
) -> None:
    pc = PlantConfig(params=vehicle, road=road, T=T, substeps=substeps)
    _ends_ok_or_diverged(simulate(np.tile([torque, -0.5 * torque], (200, 1)), pc))


@settings(max_examples=40 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vehicle=_vehicles(), road=_ROADS, dhp=_SETTINGS, T=_log_uniform(1e-3, 0.1))
def test_learning_extremes_end_ok_or_diverged(
    vehicle: VehicleParams, road: AntiSlipField, dhp: DHPSettings, T: float
) -> None:
    pc = PlantConfig(params=vehicle, road=road, T=T)
    _, run = simulation1(seed=1, steps=300, settings=dhp, plant=pc)
    _ends_ok_or_diverged(run)


@settings(max_examples=15 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vehicle=_vehicles(), road=_ROADS, name=st.sampled_from(["fuzzy", "pi"]))
def test_tracking_extremes_end_ok_or_diverged(
    vehicle: VehicleParams, road: AntiSlipField, name: str
) -> None:
    cfg = TrackingConfig(plant=PlantConfig(params=vehicle, road=road), extra_time=0.0)
    _ends_ok_or_diverged(track(name, cfg))


@settings(max_examples=10 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    vehicles=st.lists(_vehicles(), min_size=3, max_size=3),
    roads=st.lists(_ROADS, min_size=3, max_size=3),
    dhp=_SETTINGS,
)
def test_parallel_batch_extremes_never_raise(
    vehicles: list[VehicleParams], roads: list[AntiSlipField], dhp: DHPSettings
) -> None:
    from antislip.control.spec import dhp_controller

    runs = [
        BatchRun(dhp_controller(dhp, i, v, 0.01), PlantConfig(params=v, road=r), steps=300)
        for i, (v, r) in enumerate(zip(vehicles, roads, strict=True))
    ]
    runs.append(BatchRun(_pi(), PlantConfig(params=vehicles[0], road=roads[0]), "tracking"))
    res = run_batch(runs, TrackingConfig(extra_time=0.0), threads=2)
    assert res.status.shape == (4,) and np.all(res.status >= -1)


# --- runs too large to fit ----------------------------------------------------------------------


def test_a_learning_run_beyond_the_memory_limit_is_refused_with_figures(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(_validate, "machine_memory", lambda: 2 * 2**30)  # a 2 GiB machine
    with pytest.raises(AntislipInputError) as exc:
        simulation1(steps=10_000_000)
    msg = str(exc.value)
    assert "10000000 steps" in msg and "5.59 GiB" in msg and "at most 1 GiB" in msg, msg
    assert "fewer steps" in msg and "\n" not in msg


def test_memory_limit_is_a_fraction_of_the_machine_capped() -> None:
    total = _validate.machine_memory()
    limit = _validate.memory_limit()
    assert limit <= _validate.MEMORY_CAP
    if total is not None:
        assert limit == min(int(_validate.MEMORY_FRACTION * total), _validate.MEMORY_CAP)


def test_a_montecarlo_beyond_the_time_limit_is_refused_before_it_starts() -> None:
    with pytest.raises(AntislipInputError) as exc:
        simulation1_study(1_000_000, steps=10_000_000)
    msg = str(exc.value)
    assert "1e+13 steps" in msg and "at most 24 h" in msg and "fewer runs" in msg, msg


def test_the_command_line_refuses_the_issue_montecarlo(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(
        ["montecarlo", "--runs", "1000000", "--steps", "10000000", "--quiet",
         "--out", str(tmp_path / "o")]
    )  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "1e+13 steps" in err, err


def test_a_batch_keeping_huge_logs_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_validate, "machine_memory", lambda: 2**30)
    runs = [BatchRun(_pi(), steps=10_000_000, keep_log=True)] * 2
    with pytest.raises(AntislipInputError, match="a batch of 2 runs would need about"):
        run_batch(runs)


def test_a_track_beyond_the_limits_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_validate, "machine_memory", lambda: 2**30)
    cfg = TrackingConfig(plant=PlantConfig(T=1e-4), extra_time=86_400.0)
    with pytest.raises(AntislipInputError, match=r"track: 864\d+ steps would need about"):
        track("pi", cfg)


# --- seeds -------------------------------------------------------------------------------------


def test_the_largest_seed_with_two_runs_is_refused_in_one_line(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(
        ["montecarlo", "--seed", "9223372036854775807", "--runs", "2", "--steps", "10",
         "--quiet", "--out", str(tmp_path / "o")]
    )  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err, err
    assert "9223372036854775807 .. 9223372036854775808" in err
    assert "at most 9223372036854775806" in err


def test_seeds_near_the_top_give_distinct_runs() -> None:
    top = _validate.SEED_LIMIT - 2
    res = simulation1_study(2, seed=top, steps=50)
    assert [r.seed for r in res.records] == [top, top + 1]
    a, b = (DHPController(seed=s).action_weights for s in (top, top + 1))
    assert not np.array_equal(a, b)


def test_study_seeds_are_python_ints_as_before() -> None:
    # Today's seeds of today's valid inputs are unchanged: seed, seed + 1, ...
    res = simulation1_study(3, seed=7, steps=20)
    assert [r.seed for r in res.records] == [7, 8, 9]
    assert all(type(r.seed) is int for r in res.records)


@pytest.mark.parametrize(
    ("index", "value"),
    [("C_PERIOD", 0.0), ("C_PERIOD", 2.5), ("C_FORGET", 0.0), ("C_MODEL", 7.0), ("C_GAMMA", 5.0)],
)
def test_a_hand_made_dhp_spec_is_checked_before_the_parallel_batch(
    index: str, value: float
) -> None:
    # A copy period of 0 divided by zero inside the prange kernel: SystemError, not one line.
    from antislip.control import dhp
    from antislip.control.spec import VelocityControllerSpec, dhp_controller

    good = dhp_controller()
    params = good.params.copy()
    params[getattr(dhp, index)] = value
    with pytest.raises(AntislipInputError):  # the spec checks it (and a batch would again)
        run_batch([BatchRun(VelocityControllerSpec("dhp", good.code, params, good.state0))])


def test_a_hand_made_dhp_state_with_a_bad_covariance_is_refused() -> None:
    from antislip.control.dhp import S_COV
    from antislip.control.spec import VelocityControllerSpec, dhp_controller

    good = dhp_controller()
    state = good.state0.copy()
    state[S_COV : S_COV + 16] = -np.eye(4).ravel()
    with pytest.raises(AntislipInputError, match="positive semi-definite"):
        BatchRun(VelocityControllerSpec("dhp", good.code, good.params, state), steps=10)

"""The suite's controllers come from their stated procedures on the suite's plant."""

from __future__ import annotations

import dataclasses

import pytest

from antislip.control.baselines import PIParams
from antislip.control.gains import DESIGNED_PI
from antislip.control.spec import fuzzy_controller
from antislip.experiments import baseline_design as bd
from antislip.experiments.suite_design import (
    SUITE_CONTROLLERS,
    design_baselines,
    stored_designs,
    suite_entries,
    suite_plant,
)
from antislip.model.plant import PlantConfig


@pytest.fixture(scope="module")
def limiter_design() -> bd.LimiterDesign:
    """The slip limiter's procedure (about a minute) with the stored PI, run once for the two
    tests below: both would otherwise run it, the first through `design_baselines`."""
    return bd.design_slip_limiter(bd.limiter_plant(), stored_designs().pi)


@pytest.mark.slow
def test_stored_tyre_designs_are_what_the_procedures_give(
    monkeypatch: pytest.MonkeyPatch, limiter_design: bd.LimiterDesign
) -> None:
    # The procedures are deterministic: rerunning them on the tyre plant, dry asphalt, gives
    # the stored designs (docs/make_baselines.py reports the same), up to rounding and ties:
    # the fuzzy PI's scalings go through the rule table's slope, whose last bits differ
    # between numpy builds, and its v channel responds the same to every set-point weight of
    # the grid (to 1e-15), so those last bits pick the weight. A differing weight must be
    # such a tie: the stored design's response scores what the fresh one's does.
    # The limiter's procedure is deterministic: on the PI the first step gives (when it is
    # the stored one, as asserted below) its outcome is the fixture's; on another it runs.
    procedure = bd.design_slip_limiter
    given: list[PIParams] = []

    def design_slip_limiter(plant: PlantConfig, pi: PIParams) -> bd.LimiterDesign:
        given.append(pi)
        same = plant == bd.limiter_plant() and pi == stored_designs().pi
        return limiter_design if same else procedure(plant, pi)

    monkeypatch.setattr(bd, "design_slip_limiter", design_slip_limiter)
    fresh = design_baselines()
    assert given == [fresh.pi]  # the limiter is designed once, on the fresh PI
    stored = stored_designs()
    assert fresh.pi == stored.pi
    assert fresh.fuzzy is not None and stored.fuzzy is not None
    got, want = dataclasses.asdict(fresh.fuzzy), dataclasses.asdict(stored.fuzzy)
    weights = ("beta_v", "beta_omega")
    assert {k: got[k] for k in got if k not in weights} == pytest.approx(
        {k: want[k] for k in want if k not in weights}, rel=1e-12, abs=0.0
    )
    plant = suite_plant()
    for channel, name in (("v", "beta_v"), ("omega", "beta_omega")):
        if got[name] != want[name]:
            scores = []
            for params in (fresh.fuzzy, stored.fuzzy):
                spec = fuzzy_controller(params)
                cmd = bd.step_commands(channel, T=plant.T)
                load = bd.load_disturbance(channel, plant)
                m = bd.step_metrics(bd.velocity_response(spec, cmd, plant, load), channel)
                scores.append((m.settling_time + m.recovery_time, m.iae))
            assert scores[1] == pytest.approx(scores[0], rel=1e-12), channel
    assert fresh.limiter == stored.limiter
    # not carried over from the paper model, whose input gain is twice as large
    assert stored.pi != DESIGNED_PI


@pytest.mark.slow
def test_the_stored_slip_limiter_is_what_its_procedure_gives(
    limiter_design: bd.LimiterDesign,
) -> None:
    # The limiter's procedure alone (about a minute): through the suite's sensor noise, with
    # no false trigger on the dry step and on dry straights at 0.1-0.3 m/s (docs/baselines.md).
    d = limiter_design
    assert d.limiter == stored_designs().limiter
    assert d.metrics.meets_spec() and (d.n_feasible, d.n_tried) == (122, 1215)


def test_every_suite_controller_is_made_on_the_tyre_plant() -> None:
    entries, notes = suite_entries(stored_designs())
    assert [e.name for e in entries] == list(SUITE_CONTROLLERS) and notes == []
    assert [e.name for e in entries if e.upper_bound] == ["oracle"]
    assert all("tyre plant" in e.procedure or e.upper_bound for e in entries)
    assert suite_plant().variant == "tyre" and suite_plant().road.name == "surface:dry"
    with pytest.raises(ValueError, match="unknown suite controller 'pid'"):
        suite_entries(stored_designs(), ["pid"])

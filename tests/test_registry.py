"""The controller registry: one entry makes a compiled controller known everywhere.

A throwaway controller, declared in this module only, reuses the PI's kernel (dispatch code)
under a new name and parameter record; registered for a ``with`` block, it appears in the
command line's choices, in scenario files (read and written), in a sweep's points and in
the benchmark suite's controllers, and is gone again after the block.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass

import numpy as np
import pytest

from antislip.app.flags import build_parser
from antislip.app.resolve import load_scenario
from antislip.app.sweep_command import plan_points
from antislip.control.baselines import PIParams, pi_initial_state
from antislip.control.gains import DESIGNED_PI
from antislip.control.registry import (
    REGISTRY,
    BuildContext,
    ControllerEntry,
    ControllerRegistry,
    ParamTable,
    VelocityControllerSpec,
)
from antislip.errors import AntislipInputError
from antislip.experiments.suite_design import (
    SUITE_CONTROLLERS,
    stored_designs,
    suite_controllers,
    suite_entries,
)
from antislip.experiments.sweep import parse_grid
from antislip.loops import step
from antislip.names import DHP_DEPLOY_CODE, Controller


@dataclass(frozen=True)
class TwinParams:
    """The PI's four gains under other names, the rest as the designed PI's."""

    gain_v: float = DESIGNED_PI.kp_v
    integral_v: float = DESIGNED_PI.ki_v
    gain_omega: float = DESIGNED_PI.kp_omega
    integral_omega: float = DESIGNED_PI.ki_omega

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    def pi(self) -> PIParams:
        return PIParams(
            kp_v=self.gain_v, ki_v=self.integral_v, kp_omega=self.gain_omega,
            ki_omega=self.integral_omega, beta_v=DESIGNED_PI.beta_v,
            beta_omega=DESIGNED_PI.beta_omega,
        )  # fmt: skip


def _twin_spec(c: BuildContext) -> VelocityControllerSpec:
    return VelocityControllerSpec(
        "twin", Controller.PI.code, c.params.pi().packed(), pi_initial_state()
    )


TWIN = ControllerEntry(
    "twin",
    Controller.PI.code,
    _twin_spec,
    ParamTable("twin", TwinParams, {"*": TwinParams()}),
    help="the PI under other names",
    suite_rank=3,
    kernel_of="pi",
)


def _parses(argv: list[str]) -> bool:
    try:
        build_parser().parse_args(argv)
    except SystemExit:
        return False
    return True


def test_a_registered_controller_appears_everywhere_and_goes_again() -> None:
    track = {"kind": "track", "controller.name": "twin"}
    with REGISTRY.registered(TWIN):
        assert _parses(["track", "--controller", "twin"])
        scn = load_scenario(None, {**track, "controller.twin.gain_v": 50.0})
        assert scn.controller is not None
        assert scn.controller.tables()["twin"] == TwinParams(gain_v=50.0)
        text = scn.to_toml()
        assert "[controller.twin]" in text and "gain_v = 50.0" in text
        spec = scn.velocity_spec()
        assert spec.code == Controller.PI.code and spec.params[0] == 50.0
        # with the designed PI's gains it is the designed PI, number for number
        same = load_scenario(None, track).velocity_spec().params
        assert np.array_equal(same, DESIGNED_PI.packed())

        plan = plan_points(parse_grid(["controller.twin.gain_v=40,60"]), sets=track, kind="track")
        assert [p.run.controller.params[0] for p in plan.points] == [40.0, 60.0]

        assert "twin" in suite_controllers() and "twin" in SUITE_CONTROLLERS
        assert suite_controllers().index("twin") == 3  # its rank, after traction
        entries, _ = suite_entries(stored_designs(), ["twin"])
        assert [e.name for e in entries] == ["twin"] and entries[0].spec.code == Controller.PI.code
    assert "twin" not in REGISTRY.names() and "twin" not in SUITE_CONTROLLERS
    assert not _parses(["track", "--controller", "twin"])
    with pytest.raises(AntislipInputError, match="controller.name = 'twin'"):
        load_scenario(None, track)
    with pytest.raises(AntislipInputError, match="unknown key controller.twin"):
        load_scenario(None, {"kind": "track", "controller.twin.gain_v": 1.0})


def test_a_registration_is_undone_when_the_block_fails() -> None:
    with pytest.raises(RuntimeError), REGISTRY.registered(TWIN):
        assert "twin" in REGISTRY
        raise RuntimeError("inside the block")
    assert "twin" not in REGISTRY and "twin" not in [t.name for t in REGISTRY.tables()]


def test_a_name_a_code_or_a_table_registered_twice_is_refused() -> None:
    reg = REGISTRY.with_entry(TWIN)
    with pytest.raises(AntislipInputError, match="'twin' is registered already"):
        reg.with_entry(TWIN)
    table = ParamTable("twin", PIParams, {"*": PIParams()})
    with pytest.raises(AntislipInputError, match="table 'twin'"):
        reg.with_entry(ControllerEntry("twin2", 2, _twin_spec, table, kernel_of="pi"))
    # a code already dispatched is refused unless the entry says whose kernel it reuses
    with pytest.raises(AntislipInputError, match="dispatch code 2 is the kernel of 'pi'"):
        REGISTRY.with_entry(dataclasses.replace(TWIN, kernel_of=None))
    with pytest.raises(AntislipInputError, match="dispatch code 6 is the kernel of 'dhp'"):
        REGISTRY.with_entry(dataclasses.replace(TWIN, code=DHP_DEPLOY_CODE, kernel_of=None))
    deploy_twin = dataclasses.replace(TWIN, code=DHP_DEPLOY_CODE, kernel_of="dhp")
    assert "twin" in REGISTRY.with_entry(deploy_twin)  # a preset's kernel can be reused too
    with pytest.raises(AntislipInputError, match="kernel of 'pi' already.*kernel_of='pi'"):
        REGISTRY.with_entry(dataclasses.replace(TWIN, kernel_of="fuzzy"))
    with pytest.raises(AntislipInputError, match="kernel_of = 'pi', but dispatch code 97"):
        REGISTRY.with_entry(dataclasses.replace(TWIN, code=97))
    # ... and nothing of that changed the registry the package reads
    assert "twin" not in REGISTRY and len(REGISTRY.with_entry(TWIN).names()) == 8


def test_the_registry_is_frozen() -> None:
    with pytest.raises(AttributeError, match="frozen"):
        REGISTRY._installed = ControllerRegistry()  # type: ignore[misc]
    assert not hasattr(REGISTRY, "register") and not hasattr(REGISTRY, "unregister")
    with pytest.raises(TypeError):
        REGISTRY._now()._entries["twin"] = TWIN  # type: ignore[index]


@pytest.mark.parametrize("name", ["traction", "oracle", "mtte", "slip-regulator"])
@pytest.mark.parametrize("variant", ["paper", "traction"])
def test_a_tyre_controller_refuses_the_paper_s_variants(name: str, variant: str) -> None:
    sets = {"kind": "track", "plant.variant": variant, "controller.name": name}
    with pytest.raises(AntislipInputError, match=f"needs plant.variant = 'tyre'.*got {variant!r}"):
        load_scenario(None, sets)
    assert load_scenario(None, {**sets, "plant.variant": "tyre"}).controller is not None


def test_every_registered_code_is_one_the_compiled_loop_dispatches() -> None:
    dispatched = {getattr(step, n) for n in dir(step) if n.startswith("VC_")}
    assert set(REGISTRY.codes()) <= dispatched - {step.VC_PYTHON}
    wheels = {e.code for e in REGISTRY if e.measures_wheels}
    assert wheels == {step.VC_TRACTION, step.VC_ORACLE, step.VC_MTTE, step.VC_SLIP_REGULATOR}


def test_the_built_in_lists_are_the_registry_s() -> None:
    names = ("fuzzy", "pi", "dhp", "traction", "oracle", "mtte", "slip-regulator")
    assert REGISTRY.names() == names
    assert [e.name for e in REGISTRY if e.upper_bound] == ["oracle"]
    assert suite_controllers() == (
        "pi", "fuzzy", "traction", "mtte", "slip-regulator", "dhp-paper", "dhp-deploy",
        "dhp-deploy-slip", "oracle",
    )  # fmt: skip

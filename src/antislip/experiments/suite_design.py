"""The suite's controllers, each designed or pretrained by its own procedure on the suite's plant.

The suite's plant is the ``tyre`` variant on dry asphalt ([`suite_plant`][]). Nothing is
carried over from the ``paper`` model (whose input gain is twice as large, see
docs/tyre-model.md); the designs on ``paper`` stay for the reproduction. Each procedure is
the one stated for that controller, run unchanged on this plant and never re-tuned per
scenario:

* ``pi``: the PI design procedure of [`antislip.experiments.baseline_design`][]
  ([`design_pi`][antislip.experiments.baseline_design.design_pi]: velocity and yaw-rate steps
  with a load step, overshoot, settling and saturation limits, on a gain grid);
* ``fuzzy``: the same procedure for the fuzzy PI
  ([`design_fuzzy`][antislip.experiments.baseline_design.design_fuzzy]);
* ``traction``: the designed PI above plus the slip limiter of
  [`design_slip_limiter`][antislip.experiments.baseline_design.design_slip_limiter];
* ``oracle``: the designed PI with each wheel's torque capped below what the surface under
  it can carry (told the true grip and the loads: not a controller a robot could field);
* ``dhp-paper``: the paper's adaptive critic after Simulation 1 (10 000 steps, seed 0)
  learned on the suite's plant, learning on while it drives (the paper's Simulation 2);
* ``dhp-deploy``: the deploy preset (encoder-blind; docs/adaptive-critic.md), after 30 000
  steps of the excitation curriculum on the suite's plant through the suite's sensor noise,
  learning on;
* ``dhp-deploy-slip``: the slip-aware deploy critic (encoders and slip in its inputs, the
  wheels in its model), after 30 000 steps of the curriculum over the grip stages
  ([`antislip.experiments.curriculum`][], seed 0) through the suite's sensor noise (times
  0.5-2), learning on. Its own design procedure did not prefer it to the blind critic, so it
  is a row beside the preset, not the preset.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from antislip.control.baselines import FuzzyVelocityParams, PIParams
from antislip.control.dhp_controller import DHPSettings
from antislip.control.gains import DESIGNED_SLIP_LIMITER, DESIGNED_TYRE_FUZZY, DESIGNED_TYRE_PI
from antislip.control.registry import REGISTRY, BuildContext, ControllerEntry, ParamTable
from antislip.control.spec import VelocityControllerSpec, dhp_controller_spec
from antislip.control.traction import SlipLimiterParams
from antislip.errors import AntislipInputError
from antislip.experiments import baseline_design as bd
from antislip.experiments.curriculum import DEPLOY_PRETRAIN_STEPS, pretrained_deploy
from antislip.experiments.learning import simulation1
from antislip.experiments.suite import NOISE, SuiteEntry
from antislip.loops.faults import Faults
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import surface_field

#: The suite's two pretrained adaptive critics and their columns among the registered
#: controllers' (:attr:`~antislip.control.registry.ControllerEntry.suite_rank`).
CRITICS: dict[str, int] = {"dhp-paper": 60, "dhp-deploy": 61, "dhp-deploy-slip": 62}


def suite_controllers() -> tuple[str, ...]:
    """The suite's controllers, in table order: every registered one with a suite rank, and
    the pretrained critics (`CRITICS`)."""
    ranks = {e.name: e.suite_rank for e in REGISTRY if e.suite_rank is not None}
    ranked = {**ranks, **CRITICS}
    return tuple(sorted(ranked, key=lambda n: ranked[n]))


class _SuiteControllers(Sequence[str]):
    """[`suite_controllers`][] as a sequence read when used, so that a controller
    registered after import is one of the suite's wherever this list is read."""

    def __getitem__(self, i: Any) -> Any:
        return suite_controllers()[i]

    def __len__(self) -> int:
        return len(suite_controllers())

    def __repr__(self) -> str:
        return repr(suite_controllers())


#: The suite's controllers, in table order (:func:`suite_controllers`, read when used).
SUITE_CONTROLLERS: Sequence[str] = _SuiteControllers()
#: Simulation 1's length and seed for the adaptive critic's pretraining.
PRETRAIN_STEPS = 10_000
PRETRAIN_SEED = 0
#: It pretrains through the robot's sensors: the suite's sensor noise, from this seed (a
#: stream of its own, not one of the suite's seeds).
DEPLOY_NOISE_SEED = 100


def suite_plant(params: VehicleParams | None = None) -> PlantConfig:
    """The plant every suite controller is designed on: ``tyre`` on dry asphalt."""
    return PlantConfig(params=params or VehicleParams(), variant="tyre", road=surface_field("dry"))


@dataclass(frozen=True)
class SuiteDesigns:
    """What the procedures chose on the suite's plant (see the module docstring)."""

    pi: PIParams
    fuzzy: FuzzyVelocityParams | None
    limiter: SlipLimiterParams
    notes: tuple[str, ...] = ()

    def record(self, table: ParamTable) -> Any:
        """What the procedures chose for ``table`` (its designs for the tyre plant if none of
        them designs it); None where a procedure found none."""
        chosen = {"pi": self.pi, "fuzzy": self.fuzzy}
        return chosen[table.name] if table.name in chosen else table.default("tyre")

    def to_dict(self) -> dict[str, object]:
        """The designs as plain values (for ``designs.json``)."""
        return {
            "pi": self.pi.to_dict(),
            "fuzzy": None if self.fuzzy is None else self.fuzzy.to_dict(),
            "slip_limiter": self.limiter.to_dict(),
            "notes": list(self.notes),
        }


def design_baselines(
    plant: PlantConfig | None = None, progress: Callable[[str], None] | None = None
) -> SuiteDesigns:
    """Run the PI, fuzzy and slip-limiter procedures on ``plant`` (the suite's by default)."""
    pc = plant or suite_plant()
    say = progress or (lambda _msg: None)
    say("designing the PI on the tyre plant, dry asphalt")
    pi, _, _ = bd.design_pi(pc)
    notes = []
    fuzzy: FuzzyVelocityParams | None
    say("designing the fuzzy PI")
    try:
        fuzzy, _, _ = bd.design_fuzzy(pc)
    except RuntimeError as err:  # no grid point meets the specification on this plant
        fuzzy = None
        notes.append(f"fuzzy: left out, its procedure found no gains on the tyre plant ({err})")
    say("designing the slip limiter")
    limiter = bd.design_slip_limiter(bd.limiter_plant(), pi).limiter
    return SuiteDesigns(pi, fuzzy, limiter, tuple(notes))


def stored_designs() -> SuiteDesigns:
    """The procedures' stored outcome on the suite's plant ([`antislip.control.gains`][])."""
    return SuiteDesigns(DESIGNED_TYRE_PI, DESIGNED_TYRE_FUZZY, DESIGNED_SLIP_LIMITER)


def _pi_text(pi: PIParams) -> str:
    return (
        f"K_p,v = {pi.kp_v:.4g}, K_i,v = {pi.ki_v:.4g}, beta_v = {pi.beta_v:g}; "
        f"K_p,omega = {pi.kp_omega:.4g}, K_i,omega = {pi.ki_omega:.4g}, "
        f"beta_omega = {pi.beta_omega:g}"
    )


def suite_entries(
    designs: SuiteDesigns,
    names: Sequence[str] | None = None,
    *,
    plant: PlantConfig | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[SuiteEntry], list[str]]:
    """The suite's controllers ``names`` (all by default) from ``designs``; also notes on
    any left out."""
    allowed = suite_controllers()
    names = allowed if names is None else names
    unknown = [n for n in names if n not in allowed]
    if unknown:
        raise AntislipInputError(
            f"unknown suite controller {unknown[0]!r}; allowed: {', '.join(allowed)}"
        )
    pc = plant or suite_plant()
    say = progress or (lambda _msg: None)
    notes = list(designs.notes)
    out: list[SuiteEntry] = []
    for name in names:
        if name in REGISTRY:
            entry = _designed_entry(REGISTRY.get(name), designs, pc)
            if entry is not None:
                out.append(entry)
        elif name in ("dhp-deploy", "dhp-deploy-slip"):
            critic = _deploy_entry(name, pc, say)
            if isinstance(critic, str):
                notes.append(critic)
                continue
            out.append(critic)
        elif name == "dhp-paper":
            say("pretraining the adaptive critic (Simulation 1 on the tyre plant)")
            ctrl, run = simulation1(PRETRAIN_SEED, PRETRAIN_STEPS, plant=pc)
            if run.status != "ok":
                notes.append(
                    f"dhp-paper: left out, its Simulation 1 on the tyre plant diverged at step "
                    f"{run.diverged_at}"
                )
                continue
            out.append(
                SuiteEntry(
                    "dhp-paper",
                    dhp_controller_spec(ctrl),
                    f"the paper's adaptive critic after Simulation 1 ({PRETRAIN_STEPS} steps, "
                    f"seed {PRETRAIN_SEED}) on the tyre plant, dry asphalt; it goes on "
                    "learning while it drives.",
                )
            )
    return out, notes


def _deploy_entry(name: str, pc: PlantConfig, say: Callable[[str], None]) -> SuiteEntry | str:
    """The deploy critic (``dhp-deploy``, encoder-blind) or the slip-aware one
    (``dhp-deploy-slip``), pretrained; a note instead if its pretraining failed."""
    blind = name == "dhp-deploy"
    st = DHPSettings.from_preset("deploy" if blind else "deploy-slip", "tyre")
    say(f"pretraining {name} (excitation curriculum, tyre plant)")
    noisy = Faults(
        noise_v=NOISE[0], noise_omega=NOISE[1], noise_wheel=NOISE[2], noise_seed=DEPLOY_NOISE_SEED
    )
    ctrl, run = pretrained_deploy(st, pc, "tyre", DEPLOY_PRETRAIN_STEPS, PRETRAIN_SEED, noisy)
    if run.status != "ok":
        return f"{name}: left out, its pretraining {run.status_text}"
    how = (
        "the encoder-blind deploy adaptive critic (error-coordinate inputs, normalised steps, "
        "a divergence guard), after the excitation curriculum on the tyre plant, dry asphalt"
        if blind
        else "the slip-aware deploy adaptive critic (encoders and slip in its inputs, the "
        "wheels and an on-line transmission estimate in its model, slip beyond an on-line "
        "optimal-slip estimate available to its utility, off in the preset), after the "
        "excitation curriculum on the tyre plant over dry, wet, snowy and icy ground at "
        "0.5-2 times the sensor noise"
    )
    return SuiteEntry(
        name,
        dhp_controller_spec(ctrl),
        f"{how} ({DEPLOY_PRETRAIN_STEPS} steps, seed {PRETRAIN_SEED}), through the suite's "
        "sensor noise (docs/adaptive-critic.md); it goes on learning while it drives.",
    )


def _procedure(name: str, designs: SuiteDesigns) -> str:
    """One sentence: how the suite designed the registered controller ``name``."""
    lim = designs.limiter
    texts = {
        "pi": f"PI design procedure on the tyre plant, dry asphalt: {_pi_text(designs.pi)}.",
        "fuzzy": "fuzzy PI, the PI's design procedure on the tyre plant, dry asphalt.",
        "traction": "the designed PI with a per-wheel slip limiter from its procedure on the "
        f"tyre plant, dry asphalt (threshold {lim.slip_threshold:g}, cut "
        f"{lim.cut_rate:.3g} N m/s, restore {lim.restore_rate:.3g} N m/s, low-speed guard "
        f"{lim.v_guard:g} m/s), designed through the suite's sensor noise.",
        "oracle": "the designed PI with each wheel's torque capped at 0.95 of what the "
        "surface under it can carry; told the true grip and the wheel loads.",
        "mtte": "the designed PI with each wheel capped at its maximum transmissible torque "
        "(Yin, Oh and Hori 2009), estimated from the encoder and the motor torque; alpha, tau "
        "and the torque floor from the grid of antislip.experiments.traction_design on the "
        "tyre plant (least spinning on a snow step through the suite's noise, at most twice "
        "the PI's IAE of v on dry asphalt).",
        "slip-regulator": "the designed PI with an integral sliding-mode slip limit tracking "
        "an on-line optimal-slip estimate between Burckhardt curves (Sunusi et al. 2021); "
        "k_i, eta and the slip floor from the grid of antislip.experiments.traction_design on "
        "the tyre plant (least spinning on a snow step through the suite's noise, the PI's "
        "torques bit for bit on dry asphalt).",
    }
    return texts.get(name, f"{name}: its designed parameters for the tyre plant.")


def _designed_entry(
    entry: ControllerEntry, designs: SuiteDesigns, pc: PlantConfig
) -> SuiteEntry | None:
    """The suite's entry of a registered controller from ``designs`` (None: not designed)."""
    params = None if entry.table is None else designs.record(entry.table)
    if entry.table is not None and params is None:
        return None  # its procedure found no parameters (noted in designs.notes)
    context = BuildContext(params, pc.params, pc.T, designs={"slip_limiter": designs.limiter})
    per_vehicle = None
    if entry.upper_bound:  # told the robot (the oracle: the wheel loads)

        def per_vehicle(v: VehicleParams) -> VelocityControllerSpec:
            return entry.spec(replace(context, vehicle=v))

    return SuiteEntry(
        entry.name,
        entry.spec(context),
        _procedure(entry.name, designs),
        upper_bound=entry.upper_bound,
        per_vehicle=per_vehicle,
    )


__all__ = [
    "PRETRAIN_SEED",
    "PRETRAIN_STEPS",
    "CRITICS",
    "SUITE_CONTROLLERS",
    "SuiteDesigns",
    "design_baselines",
    "stored_designs",
    "suite_controllers",
    "suite_entries",
    "suite_plant",
]

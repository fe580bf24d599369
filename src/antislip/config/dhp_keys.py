"""The ``[controller.dhp]`` table of a scenario file (the adaptive critic's settings) and the
``controller.weights`` file it starts from.

``preset = "paper"`` (the default) or ``"deploy"`` picks the defaults
([`from_preset`][antislip.control.dhp_controller.DHPSettings.from_preset], with the baseline that
suits the scenario's slip variant); every other key of the table overrides one of them.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from antislip.config.checks import (
    Table,
    bad,
    field_names,
    number,
    path_in,
    record,
    to_int,
    to_str,
)
from antislip.control.dhp_controller import CHOICES, DHPController, DHPSettings
from antislip.control.dhp_settings import STRUCTURAL
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams


def _flag(key: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise bad(key, value, "must be true or false")
    return value


def _choice(name: str) -> Callable[[str, Any], str]:
    return lambda k, v: to_str(k, v, CHOICES[name])


#: Field -> the converter of its value in a scenario file.
DHP_CONVS: dict[str, Callable[[str, Any], Any]] = {
    **{n: number for n in field_names(DHPSettings)},
    "copy_period": lambda k, v: to_int(k, v, 1),
    **{n: _choice(n) for n in CHOICES},
    "normalized": _flag,
}


def dhp_settings(table: Table, variant: str) -> DHPSettings:
    """The settings a ``[controller.dhp]`` table describes for a plant of ``variant``."""
    preset = table.get("preset", DHP_CONVS["preset"], "paper")
    # The keys that pick a deploy configuration (wheels = "slip": the slip-aware critic, whose
    # designed settings are then the other keys' defaults) go to the preset's own rules.
    picks = ("wheels", "base", "model") if preset == "deploy" else ()
    changes = {k: table.get(k, DHP_CONVS[k], None) for k in picks if table.has(k)}
    default = DHPSettings.from_preset(preset, variant, **changes)
    return record(table, DHPSettings, default, DHP_CONVS)


def weights_file(
    t: Table, base: Path, vehicle: VehicleParams, T: float, dhp: DHPSettings | None = None
) -> str | None:
    """The table's ``weights`` path, checked now: readable, same vehicle, same T, and learned
    by a controller of the same preset whose networks read what this one's read (the fields
    of `STRUCTURAL` give the weights their meaning; the
    learning rates may change, the learning goes on with this scenario's). Without ``dhp``
    (a Monte Carlo study, which runs the file's own settings) only the first three."""
    weights: str | None = t.get("weights", lambda k, v: path_in(base, k, v), None)
    if weights is not None:
        try:
            loaded = DHPController.load(weights, params=vehicle)
        except AntislipInputError as exc:
            raise bad(t.key("weights"), t.data["weights"], str(exc)) from None
        if loaded.T != T:
            raise bad(
                t.key("weights"),
                t.data["weights"],
                f"learned with T = {loaded.T:g} s; this scenario samples at T = {T:g} s",
            )
        fields: tuple[str, ...] = () if dhp is None else STRUCTURAL
        if dhp is not None and loaded.settings.preset != dhp.preset:
            fields = ("preset",)  # the rest follows from it
        differ = [
            f"{k} = {getattr(loaded.settings, k)!r}"
            for k in fields
            if getattr(loaded.settings, k) != getattr(dhp, k)
        ]
        if differ:
            raise AntislipInputError(
                f"{t.key('weights')}: {weights} was learned with {', '.join(differ)}; this "
                "scenario's controller.dhp differs (set it to match, e.g. --preset)"
            )
    return weights

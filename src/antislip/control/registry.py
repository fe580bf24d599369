"""The compiled velocity controllers, each declared once: what the compiled loop runs.

A [`ControllerEntry`][] says everything the package needs to know about one compiled
velocity controller: its name (what users write, ``--controller pi``), its dispatch code in
the compiled loop ([`antislip.loops.step`][]), the scenario table it reads its parameters
from (a [`ParamTable`][]: the record and its designed defaults per plant variant), whether
it reads the wheel encoders, whether it is told the truth (an upper bound such as the oracle,
not a controller a robot could field), and its builders: the [`VelocityControllerSpec`][]
from its parameters, and from an instance of its Python class.

The command line, scenario files, sweeps and the benchmark suite read the controllers from
``REGISTRY``, an [`ActiveRegistry`][]: a frozen [`ControllerRegistry`][] of the built-in
entries ([`antislip.control.builtin_controllers`][]), swapped only for the length of a
[`ActiveRegistry.registered`][] block, so a test (or a study) can add a controller for a
while and leave the registry as it found it. A registry refuses, in one line, a name, a
dispatch code or a table given twice (a controller that reuses another's kernel says so,
``kernel_of``). Adding a compiled controller is three files: its module (kernel, parameter
record, Python class), its branch of the dispatch in [`antislip.loops.step`][], and its entry
in [`antislip.control.builtin_controllers`][].
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.dhp_controller import DHPController, check_packed
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams
from antislip.names import DHP_DEPLOY_CODE, Controller


@dataclass(frozen=True)
class VelocityControllerSpec:
    """What the compiled loop needs to run one velocity controller.

    Parameters
    ----------
    name : str
        Label for reports.
    code : int
        Dispatch code (a registered controller's, [`ControllerEntry.codes`][]).
    params : numpy.ndarray
        Packed parameters (float64).
    state0 : numpy.ndarray
        Initial internal state (float64); copied for every run.
    """

    name: str
    code: int
    params: np.ndarray
    state0: np.ndarray

    def __post_init__(self) -> None:
        codes = REGISTRY.codes()
        if self.code not in codes:
            raise AntislipInputError(f"controller code = {self.code!r} is not one of {codes}")
        object.__setattr__(self, "params", _validate.finite_array("controller params", self.params))
        object.__setattr__(self, "state0", _validate.finite_array("controller state", self.state0))
        if self.code in (Controller.DHP.code, DHP_DEPLOY_CODE):  # a kernel must fit its arrays
            check_packed(self.params, self.state0, self.code)


# --- the records ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ParamTable:
    """A ``[controller.NAME]`` table of a scenario file: a parameter record and its defaults.

    Parameters
    ----------
    name : str
        The table's name (``pi`` reads ``[controller.pi]``).
    record : type
        The frozen parameter record (a dataclass with ``to_dict()``) the table fills.
    defaults : Mapping
        Plant variant -> the designed record for that plant; ``"*"``: for any other variant.
    plant_keys : tuple of str
        Fields the scenario's plant sets, not the table (the PI's sampling interval ``T``).
    own_rules : bool
        Read by rules of its own, not field by field (the adaptive critic's presets,
        [`antislip.app.dhp_table`][]).
    """

    name: str
    record: type
    defaults: Mapping[str, Any]
    plant_keys: tuple[str, ...] = ()
    own_rules: bool = False

    def __post_init__(self) -> None:
        if "*" not in self.defaults:
            raise ValueError(f"table {self.name!r}: defaults need a '*' entry (any variant)")

    def default(self, variant: str) -> Any:
        """The designed record for a plant of slip ``variant``."""
        return self.defaults.get(variant, self.defaults["*"])


@dataclass(frozen=True)
class BuildContext:
    """What a scenario gives a controller's builder besides its table.

    Parameters
    ----------
    params : Any
        The record of the entry's table (`ControllerEntry.table`), or None.
    vehicle : VehicleParams
        The robot it drives.
    T : float
        Sampling interval [s].
    seed : int
        Seed of any weights it draws (the adaptive critic's).
    start : DHPController, optional
        A learning controller's start (loaded or pretrained weights); fresh weights if None.
    designs : Mapping
        Other designed parts a procedure chose (``slip_limiter``); the stored designs if absent.
    """

    params: Any
    vehicle: VehicleParams
    T: float = 0.01
    seed: int = 0
    start: DHPController | None = None
    designs: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerEntry:
    """One compiled velocity controller, declared once (see the module docstring).

    Parameters
    ----------
    name : str
        What users write (``--controller``, ``controller.name``).
    code : int
        Its dispatch code in [`antislip.loops.step`][].
    build : callable
        ``build(context) -> VelocityControllerSpec`` ([`BuildContext`][]).
    table : ParamTable, optional
        The scenario table its parameters come from (None: it has none).
    python : type, optional
        Its Python class; ``from_python(obj)`` gives the spec of an instance.
    measures_wheels : bool
        Whether it reads the wheel encoders.
    upper_bound : bool
        Told the truth (the grip): a bound beside the ranks, not a controller a robot fields.
    plant : str, optional
        The only slip variant it means anything on (``tyre``: it reads a wheel's slip, which
        the paper's variants do not model); a scenario of another variant is refused.
    learns : bool
        An adaptive critic: it starts from weights (loaded, pretrained or drawn from a seed).
    extra_codes : tuple of int
        Other dispatch codes its specs may carry (a preset's own kernel).
    help : str
        A few words for ``--help``.
    suite_rank : int, optional
        Its column in the benchmark suite's tables (lower first); None: not in the suite.
    kernel_of : str, optional
        The registered controller whose kernel (dispatch ``code``) it reuses; None: its code
        is its own.
    """

    name: str
    code: int
    build: Callable[[BuildContext], VelocityControllerSpec]
    table: ParamTable | None = None
    python: type | None = None
    from_python: Callable[[Any], VelocityControllerSpec] | None = None
    measures_wheels: bool = False
    upper_bound: bool = False
    plant: str | None = None
    learns: bool = False
    extra_codes: tuple[int, ...] = ()
    help: str = ""
    suite_rank: int | None = 50
    kernel_of: str | None = None

    def __post_init__(self) -> None:
        if (self.python is None) != (self.from_python is None):
            raise ValueError(f"controller {self.name!r}: give python and from_python together")

    @property
    def codes(self) -> tuple[int, ...]:
        """Every dispatch code its specs may carry."""
        return (self.code, *self.extra_codes)

    def design_variant(self, variant: str) -> str:
        """The variant whose designed defaults it starts from on a plant of ``variant``."""
        return self.plant or variant

    def check_variant(self, variant: str) -> None:
        """Refuse, in one line, a plant of slip ``variant`` it means nothing on."""
        if self.plant is not None and variant != self.plant:
            raise AntislipInputError(
                f"controller.name = {self.name!r} needs plant.variant = {self.plant!r} (it "
                f"reads a wheel's slip, which {variant!r} does not model); got {variant!r}"
            )

    def spec(self, context: BuildContext) -> VelocityControllerSpec:
        """Its spec for ``context``."""
        return self.build(context)

    def default_spec(self, vehicle: VehicleParams | None = None) -> VelocityControllerSpec:
        """Its spec with the designed defaults (for the ``paper`` plant unless it has its own)."""
        params = None if self.table is None else self.table.default(self.design_variant("paper"))
        return self.build(BuildContext(params, vehicle or VehicleParams()))


class ControllerRegistry:
    """The compiled velocity controllers by name, in the order the command line lists them.

    A registry is frozen: it is built whole from its entries, each checked against those
    before it (a name, a dispatch code or a table given twice is one clear
    [`AntislipInputError`][antislip.errors.AntislipInputError]), and [`with_entry`][] gives a
    new registry with one more. The registry the package reads, ``REGISTRY``, changes only
    inside [`ActiveRegistry.registered`][].
    """

    __slots__ = ("_entries", "_tables")
    _entries: Mapping[str, ControllerEntry]
    _tables: Mapping[str, ParamTable]

    def __init__(
        self, entries: tuple[ControllerEntry, ...] = (), tables: tuple[ParamTable, ...] = ()
    ) -> None:
        ents: dict[str, ControllerEntry] = {}
        tabs: dict[str, ParamTable] = {t.name: t for t in tables}
        for e in entries:
            _admit(ents, tabs, e)
        object.__setattr__(self, "_entries", MappingProxyType(ents))
        object.__setattr__(self, "_tables", MappingProxyType(tabs))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"a {type(self).__name__} is frozen; with_entry() gives a new one")

    def _now(self) -> ControllerRegistry:
        """The frozen registry the queries read (itself; the active one's installed one)."""
        return self

    def with_entry(self, entry: ControllerEntry) -> ControllerRegistry:
        """A new frozen registry: these entries and ``entry`` (checked as the constructor)."""
        now = self._now()
        return ControllerRegistry((*now._entries.values(), entry), tuple(now._tables.values()))

    def __iter__(self) -> Iterator[ControllerEntry]:
        return iter(tuple(self._now()._entries.values()))

    def __contains__(self, name: object) -> bool:
        return name in self._now()._entries

    def names(self) -> tuple[str, ...]:
        """Every controller's name."""
        return tuple(self._now()._entries)

    def fixed_names(self) -> tuple[str, ...]:
        """The names of the controllers that do not learn (built from their table alone)."""
        return tuple(e.name for e in self if not e.learns)

    def learning_names(self) -> tuple[str, ...]:
        """The names of the adaptive critics."""
        return tuple(e.name for e in self if e.learns)

    def tables(self) -> tuple[ParamTable, ...]:
        """The parameter tables the controllers read, each once."""
        return tuple(self._now()._tables.values())

    def codes(self) -> list[int]:
        """Every dispatch code a registered controller's spec may carry, sorted."""
        return sorted({c for e in self for c in e.codes})

    def get(self, name: str) -> ControllerEntry:
        """The entry of ``name``; an [`AntislipInputError`][antislip.errors.AntislipInputError]
        naming the allowed ones otherwise."""
        try:
            return self._now()._entries[name]
        except (KeyError, TypeError):
            allowed = ", ".join(self.names())
            raise AntislipInputError(
                f"unknown velocity controller {name!r}; allowed: {allowed}"
            ) from None

    def spec_for(
        self, name: str, tables: Mapping[str, Any], context: BuildContext
    ) -> VelocityControllerSpec:
        """The one "scenario table -> compiled spec" decision: controller ``name`` from the
        records of its table in ``tables`` (table name -> record) and ``context``."""
        entry = self.get(name)
        params = None if entry.table is None else tables[entry.table.name]
        return entry.build(dataclasses.replace(context, params=params))


def _admit(
    entries: dict[str, ControllerEntry], tables: dict[str, ParamTable], entry: ControllerEntry
) -> None:
    """Add ``entry`` to a registry being built, or refuse it in one line."""
    if entry.name in entries:
        raise AntislipInputError(f"controller {entry.name!r} is registered already")
    # each code's owner: the controller whose own kernel it is (not one that reuses it)
    owner = {c: e.name for e in entries.values() if e.kernel_of is None for c in e.codes}
    for c in entry.codes:
        if c not in owner:
            continue
        if not (c == entry.code and entry.kernel_of == owner[c]):
            raise AntislipInputError(
                f"controller {entry.name!r}: dispatch code {c} is the kernel of {owner[c]!r} "
                f"already (a controller that reuses it says kernel_of={owner[c]!r})"
            )
    if entry.kernel_of is not None and owner.get(entry.code) != entry.kernel_of:
        raise AntislipInputError(
            f"controller {entry.name!r}: kernel_of = {entry.kernel_of!r}, but dispatch code "
            f"{entry.code} is not that registered controller's"
        )
    t = entry.table
    if t is not None and tables.get(t.name, t) != t:
        raise AntislipInputError(f"table {t.name!r} is registered already with another record")
    entries[entry.name] = entry
    if t is not None:
        tables.setdefault(t.name, t)


class ActiveRegistry(ControllerRegistry):
    """The registry the package reads (``REGISTRY``): a frozen registry, swapped only by
    [`registered`][] for the length of a ``with`` block."""

    __slots__ = ("_installed",)
    _installed: ControllerRegistry

    def __init__(self, base: ControllerRegistry) -> None:
        super().__init__()
        object.__setattr__(self, "_installed", base)

    def _now(self) -> ControllerRegistry:
        return self._installed

    @contextmanager
    def registered(self, entry: ControllerEntry) -> Iterator[ControllerEntry]:
        """Read ``entry`` as one more controller for the ``with`` block; on leaving, however,
        the registry is the one it was before."""
        before = self._now()
        object.__setattr__(self, "_installed", before.with_entry(entry))
        try:
            yield entry
        finally:
            object.__setattr__(self, "_installed", before)


#: The registry the package reads: the built-in controllers
#: ([`antislip.control.builtin_controllers`][]) once ``antislip.control`` is imported.
REGISTRY = ActiveRegistry(ControllerRegistry())


def install_builtins(registry: ControllerRegistry) -> None:
    """Make ``registry`` the one ``REGISTRY`` reads, once ([`antislip.control`][] does it on
    import, with the built-in controllers)."""
    if REGISTRY.names():
        raise RuntimeError("the built-in controllers are installed already")
    object.__setattr__(REGISTRY, "_installed", registry)


#: :data:`REGISTRY` under the name the package exports (``antislip.CONTROLLER_REGISTRY``).
CONTROLLER_REGISTRY = REGISTRY


__all__ = [
    "CONTROLLER_REGISTRY",
    "REGISTRY",
    "ActiveRegistry",
    "BuildContext",
    "ControllerEntry",
    "ControllerRegistry",
    "ParamTable",
    "VelocityControllerSpec",
    "install_builtins",
]

"""The element contract: what every element kind declares, back-end neutral.

An element is a frozen dataclass with a ``name``. Each of its other fields is declared once, as
a dataclass field made by ``param`` (a number, a choice, a table, ...) or ``node_field`` (a node it
connects), which carry its unit, meaning and role as the field's metadata. The kind's ``FIELDS``
(name, unit, default, meaning: read by the registry, the scene loader, the netlist writer and
reader, the docs table and ``analog elements``) and ``NODE_ROLES`` (the fields that name nodes,
in order) are derived from those fields, so the two cannot disagree. Its physics is one method,
``laws(s)``, which returns sympy expressions built on the symbols that ``s`` (a ``LawSymbols``)
hands out:

- ``s.pressure(node)``: the node's gauge pressure, kPa (0 for the atmosphere);
- ``s.state(element, k)``: the element's own k-th state (a valve's dome position, mm);
- ``s.constant(value)`` / ``s.profile(profile)``: a parameter, or an input over time.

Nothing here is ngspice or scipy: the ODE assembler (``backends/ode/assemble``) and the netlist
writer (``backends/spice/netlist``) both read these laws, so each law exists once.

Units (the analogue of ``docs/model.md``): pressure kPa (V), flow SLPM (A), capacitance
SLPM s/kPa (F), dome position mm (V on a 1 F capacitor). The atmosphere is the node ``atm``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, Union

from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE, check_name, check_node, check_number
from analog.model.params import ParameterError

if TYPE_CHECKING:  # the laws are sympy expressions, built only when asked for (``laws``): a kind's
    import sympy as sp  # declarations, and a circuit made of them, load no symbolic algebra

#: Marks a field without a default.
REQUIRED = object()
#: The unit of a field that takes a file (a path, relative to the scene file in a scene) or
#: the same data as a table inline (an actuator's curve).
FILE_OR_TABLE = "file or table"


#: The roles of a field, what its value is: how a scene and a netlist take it.
ROLES = ("node", "number", "profile", "flag", "choice", "text", "table", "file", "params")


@dataclass(frozen=True)
class FieldSpec:
    """One field of an element kind: its name, unit ("" when dimensionless, "node" for a node,
    "profile" suffix when it may vary in time), default (``REQUIRED`` when none), meaning and
    role (one of ``ROLES``). Derived from the kind's dataclass field (``field_specs``)."""

    name: str
    unit: str
    doc: str
    default: object = REQUIRED
    role: str = "number"

    @property
    def required(self) -> bool:
        """True when the field has no default."""
        return self.default is REQUIRED


def _role_of(unit: str) -> str:
    if unit == "node":
        return "node"
    if unit.endswith("profile"):
        return "profile"
    if unit == "true/false":
        return "flag"
    if unit == FILE_OR_TABLE:
        return "file"
    return "number"


def param(default: object = REQUIRED, *, unit: str = "", help: str, role: str | None = None) -> Any:
    """The one declaration of an element's field: ``name: type = param(default, unit=..., help=...)``
    in the kind's dataclass. ``unit`` as ``FieldSpec.unit``; ``role`` (one of ``ROLES``) is taken
    from the unit when not given (node, profile, true/false, file or table; else a number). A
    mutable default (a table) is copied for each element. Returns a ``dataclasses.field``."""
    role = role or _role_of(unit)
    if role not in ROLES:
        raise ValueError(f"role {role!r}: expected one of {ROLES}")
    metadata = {"unit": unit, "help": help, "role": role}
    if default is REQUIRED:
        return field(metadata=metadata)
    if isinstance(default, dict):
        return field(default_factory=lambda: dict(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def node_field(default: object = REQUIRED, *, help: str) -> Any:
    """A field that names a node the element connects (``ATMOSPHERE`` for the atmosphere)."""
    return param(default, unit="node", help=help, role="node")


def field_specs(cls: type) -> tuple[FieldSpec, ...]:
    """The ``FieldSpec`` of every field of the element kind ``cls`` but its ``name``, in the
    dataclass's order, from the metadata ``param`` and ``node_field`` put there."""
    out = []
    for f in dataclasses.fields(cls):
        if f.name == "name":
            continue
        if "help" not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name}: declare it with param(...) or node_field(...)")
        if f.default is not dataclasses.MISSING:
            default: object = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = REQUIRED
        out.append(FieldSpec(f.name, f.metadata["unit"], f.metadata["help"], default, f.metadata["role"]))
    return tuple(out)


class _Derived:
    """A class attribute computed once per element kind from its dataclass fields (the kind is
    a dataclass only after its class body has run, so this is read lazily)."""

    def __init__(self, compute) -> None:
        self.compute = compute

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = f"_derived_{name}"

    def __get__(self, obj: object, owner: type) -> Any:
        if self.slot not in owner.__dict__:  # each kind its own, not a base class's
            setattr(owner, self.slot, self.compute(owner) if dataclasses.is_dataclass(owner) else ())
        return owner.__dict__[self.slot]


@dataclass(frozen=True)
class Branched:
    """A law that differs on the two sides of a valve's x_open: ``closed`` for x <= x_open,
    ``opened`` for x > x_open (the switch of element ``switch``)."""

    switch: str
    closed: sp.Expr
    opened: sp.Expr

    def pick(self, branches: Mapping[str, str]) -> sp.Expr:
        """The expression on the branch ``branches[switch]`` (``closed`` or ``open``)."""
        return self.opened if branches[self.switch] == "open" else self.closed


Law = Union["sp.Expr", Branched]


@dataclass(frozen=True)
class Flow:
    """A flow ``rate`` (SLPM) from node ``a`` to node ``b``."""

    a: str
    b: str
    rate: Law


@dataclass(frozen=True)
class State:
    """An element's own state: ``symbol`` (from ``s.state``), its value at t = 0, its rate of
    change (units of the state per s) and the trace name it is reported as."""

    symbol: sp.Symbol
    initial: float
    rate: Law
    trace: str


@dataclass(frozen=True)
class Switch:
    """A valve's branch switch: the state ``symbol`` crosses ``x_open_mm``; closed for
    x <= x_open, open above (Eqs. 13, 36, 37 jump there)."""

    symbol: sp.Symbol
    x_open_mm: float


@dataclass(frozen=True)
class Laws:
    """What one element contributes: flows between nodes, capacitances to the atmosphere
    (node, C(p) in SLPM s/kPa as an expression of that node's pressure), own states, a branch
    switch (valves) and extra traces (name -> expression) it can report."""

    flows: tuple[Flow, ...] = ()
    capacitances: tuple[tuple[str, sp.Expr], ...] = ()
    states: tuple[State, ...] = ()
    switch: Switch | None = None
    traces: Mapping[str, Law] = field(default_factory=dict)


class LawSymbols(Protocol):
    """The symbols an element builds its laws on (see the module docstring)."""

    def pressure(self, node: str) -> sp.Expr: ...
    def state(self, element: str, k: int = 0) -> sp.Symbol: ...
    def constant(self, value: float) -> sp.Expr: ...
    def profile(self, profile: Profile) -> sp.Expr: ...


class Element:
    """Base of the element kinds; subclasses are frozen dataclasses with a ``name``."""

    KIND: ClassVar[str] = ""
    #: one line on what it is, for ``analog elements`` and docs/scenes.md
    SUMMARY: ClassVar[str] = ""
    #: its fields but ``name`` (``field_specs``), derived from the dataclass
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = _Derived(field_specs)  # type: ignore[assignment]
    #: the fields that name its nodes, in their order
    NODE_ROLES: ClassVar[tuple[str, ...]] = _Derived(  # type: ignore[assignment]
        lambda cls: tuple(f.name for f in field_specs(cls) if f.role == "node")
    )

    name: str

    if TYPE_CHECKING:  # every kind is a dataclass whose first field is ``name``: for cls(...) and replace()
        __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

        def __init__(self, name: str, *args: Any, **kwargs: Any) -> None: ...

    def nodes(self) -> tuple[str, ...]:
        """The nodes it connects, in ``NODE_ROLES`` order (``atm`` for the atmosphere)."""
        return tuple(getattr(self, role) for role in self.NODE_ROLES)

    def profiles(self) -> dict[str, Profile]:
        """Its fields that vary in time (field -> profile); None fields left out."""
        return {f.name: getattr(self, f.name) for f in self.FIELDS if isinstance(getattr(self, f.name, None), Profile)}

    def breakpoints(self) -> tuple[float, ...]:
        """Times where its inputs have corners, s."""
        return tuple(t for p in self.profiles().values() for t in p.breakpoints())

    def driven_nodes(self) -> dict[str, Profile]:
        """Nodes whose pressure it imposes (node -> profile, kPa)."""
        return {}

    def laws(self, s: LawSymbols) -> Laws:
        """Its physics on the symbols of ``s``."""
        raise NotImplementedError

    def capacitance_nodes(self) -> tuple[str, ...]:
        """The nodes it puts capacitance on: those of ``laws(s).capacitances``, known without
        building the laws (so a circuit is validated without sympy; the kinds with a capacitance
        build it on these nodes, and a test keeps the two equal for every kind)."""
        return ()

    def trace_names(self) -> tuple[str, ...]:
        """The traces it can report besides node pressures (``q(name)``, ``x(name)``, ...)."""
        return ()


def set_number(element, field_name: str, *, positive: bool = False, nonneg: bool = False) -> None:
    """Validate the number field ``field_name`` of ``element`` in place (``check_number``: a
    finite number, optionally > 0 or >= 0), stored as a float."""
    value = check_number(f"{element.name}.{field_name}", getattr(element, field_name), positive=positive, nonneg=nonneg)
    object.__setattr__(element, field_name, value)


def checked_name(element, *node_fields: str) -> None:
    """Validate ``element.name`` and its node fields in place (dataclass post-init)."""
    object.__setattr__(element, "name", check_name("element name", element.name))
    for f in node_fields:
        object.__setattr__(element, f, check_node(f"{element.name}.{f}", getattr(element, f)))


def one_node(element, refusal: str) -> None:
    """Validate a one-node element's ``name`` and ``node``; the atmosphere is refused with
    ``refusal``, the reason this element cannot sit there."""
    checked_name(element, "node")
    if element.node == ATMOSPHERE:
        raise ParameterError(f"{element.name}: {refusal}")


def two_nodes(element, what: str) -> None:
    """Validate a two-node element (fields ``a``, ``b``): two different nodes."""
    checked_name(element, "a", "b")
    if element.a == element.b:
        raise ParameterError(f"{element.name}: a {what} needs two different nodes, got {element.a} twice")


def check_profile(element, field_name: str, *, positive: bool = False, nonneg: bool = False) -> None:
    """A Profile field (None allowed) whose values must stay > 0 or >= 0. A plain number is a
    constant input (``Profile.constant``), as in a scene, and is stored as that profile."""
    value = getattr(element, field_name)
    if value is None:
        return
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = Profile.constant(check_number(f"{element.name}.{field_name}", value))
        object.__setattr__(element, field_name, value)
    if not isinstance(value, Profile):
        raise ParameterError(f"{element.name}.{field_name}: expected a number or a Profile, got {type(value).__name__}")
    low = min(v for _, v in value.points)
    if positive and not low > 0:
        raise ParameterError(f"{element.name}.{field_name}: must stay > 0 at every point, got {low}")
    if nonneg and low < 0:
        raise ParameterError(f"{element.name}.{field_name}: must stay >= 0 at every point, got {low}")

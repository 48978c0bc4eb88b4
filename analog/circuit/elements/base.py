"""The element contract: what every element kind declares, back-end neutral.

An element is a frozen dataclass with a ``name``. Its kind declares, as class data, its
``FIELDS`` (name, unit, default, meaning: read by the registry, the scene loader, the netlist
reader, the docs table and ``analog elements``) and its ``NODE_ROLES`` (the fields that name
nodes). Its physics is one method, ``laws(s)``, which returns sympy expressions built on the
symbols that ``s`` (a ``LawSymbols``) hands out:

- ``s.pressure(node)``: the node's gauge pressure, kPa (0 for the atmosphere);
- ``s.state(element, k)``: the element's own k-th state (a valve's dome position, mm);
- ``s.constant(value)`` / ``s.profile(profile)``: a parameter, or an input over time.

Nothing here is ngspice or scipy: the ODE assembler (``backends/ode/assemble``) and the netlist
writer (``backends/spice/netlist``) both read these laws, so each law exists once.

Units (the analogue of ``docs/model.md``): pressure kPa (V), flow SLPM (A), capacitance
SLPM s/kPa (F), dome position mm (V on a 1 F capacitor). The atmosphere is the node ``atm``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar, Mapping, Protocol, Union

from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE, check_name, check_node, check_number
from analog.model.params import ParameterError

if TYPE_CHECKING:   # the laws are sympy expressions, built only when asked for (``laws``): a kind's
    import sympy as sp   # declarations, and a circuit made of them, load no symbolic algebra

#: Marks a field without a default.
REQUIRED = object()
#: The unit of a field that takes a file (a path, relative to the scene file in a scene) or
#: the same data as a table inline (an actuator's curve).
FILE_OR_TABLE = "file or table"


@dataclass(frozen=True)
class FieldSpec:
    """One field of an element kind: its name, unit ("" when dimensionless, "node" for a node,
    "profile" suffix when it may vary in time), default (``REQUIRED`` when none) and meaning."""

    name: str
    unit: str
    doc: str
    default: object = REQUIRED

    @property
    def required(self) -> bool:
        """True when the field has no default."""
        return self.default is REQUIRED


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
    FIELDS: ClassVar[tuple[FieldSpec, ...]] = ()
    NODE_ROLES: ClassVar[tuple[str, ...]] = ()

    name: str

    def nodes(self) -> tuple[str, ...]:
        """The nodes it connects, in ``NODE_ROLES`` order (``atm`` for the atmosphere)."""
        return tuple(getattr(self, role) for role in self.NODE_ROLES)

    def profiles(self) -> dict[str, Profile]:
        """Its fields that vary in time (field -> profile); None fields left out."""
        return {f.name: getattr(self, f.name) for f in self.FIELDS
                if isinstance(getattr(self, f.name, None), Profile)}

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

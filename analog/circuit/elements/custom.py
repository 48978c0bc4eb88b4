"""A user-defined flow element: the law Q(dp, pa, pb) written as text (``model/law_text``).

The text is parsed once, where the element is made, by the whitelist parser; the element's
laws are that sympy expression with the variables replaced by the node pressures and each
parameter by a circuit constant, so every back end renders it like a built-in law (ngspice as a
behavioural current through the netlist writer's generic form, scipy and compiled from the
assembled ODE).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache, cached_property
from typing import TYPE_CHECKING

from analog.circuit.elements.base import Element, Flow, Laws, node_field, param, two_nodes
from analog.model.checks import check_number
from analog.model.params import ParameterError

if TYPE_CHECKING:
    import sympy as sp

#: the law's variables, kPa: dp = p(a) - p(b), and the two gauge pressures
VARIABLE_NAMES = ("dp", "pa", "pb")


@cache
def variables() -> dict:
    """The law's variables as sympy symbols, by name (sympy is loaded for a custom element only)."""
    import sympy as sp

    return {name: sp.Symbol(name, real=True) for name in VARIABLE_NAMES}


@dataclass(frozen=True)
class Custom(Element):
    """A flow ``flow`` (SLPM, from ``a`` to ``b``) written as text in ``dp`` = p(a) - p(b),
    ``pa``, ``pb`` (kPa) and the named numbers ``params``, e.g.
    ``Custom("nozzle", "n", "atm", "k * sign(dp) * abs(dp)**1.5", {"k": 0.02})``; or, from
    Python, as a sympy expression in symbols of those names (held to the same whitelist).

    ``params`` is given as a mapping and kept as a tuple of (name, value) pairs, so the element
    stays hashable and comparable like the others; ``parameters`` gives the dict back.
    """

    KIND = "custom"
    SUMMARY = "user-defined flow law Q(dp, pa, pb) written as text (docs/scenes.md, user-defined elements)"

    name: str
    a: str = node_field(help="upstream node: dp = p(a) - p(b)")
    b: str = node_field(help="downstream node (atm for a flow to the atmosphere)")
    flow: str | sp.Expr = param(
        unit="SLPM", role="text", help="the law: flow from a to b in dp, pa, pb (kPa) and the params"
    )
    params: Mapping[str, float] | tuple = param(
        {}, unit="table", role="table", help="parameters of the law, name = number"
    )

    def __post_init__(self) -> None:
        two_nodes(self, "custom element")
        raw = self.params
        if isinstance(raw, Mapping):
            raw = tuple(raw.items())
        if not isinstance(raw, tuple) or not all(isinstance(p, tuple) and len(p) == 2 for p in raw):
            raise ParameterError(
                f"{self.name}.params: expected a table of name = number, got {type(self.params).__name__}"
            )
        pairs = tuple((k, check_number(f"{self.name}.params.{k}", v)) for k, v in raw)
        if len({k for k, _ in pairs}) != len(pairs):
            raise ParameterError(f"{self.name}.params: a parameter is given twice")
        object.__setattr__(self, "params", pairs)
        from analog.model.law_text import check_param_names

        check_param_names(self.parameters, variables(), f"{self.name}.params")
        _ = self.law  # parse now: a bad law is refused where the element is made

    @property
    def parameters(self) -> dict[str, float]:
        """Parameter name -> value."""
        return dict(self.params)

    @cached_property
    def law(self) -> sp.Expr:
        """The law in the symbols ``variables()`` and the parameters' (``law_text.param_symbol``):
        parsed from text, or a sympy expression held to the same rules."""
        import sympy as sp

        from analog.model.law_text import check_law, parse_law

        if isinstance(self.flow, sp.Basic):
            return check_law(self.flow, variables(), self.parameters, f"{self.name}.flow")
        return parse_law(self.flow, variables(), self.parameters, f"{self.name}.flow")

    def laws(self, s):
        pa, pb = s.pressure(self.a), s.pressure(self.b)
        from analog.model.law_text import param_symbol

        v = variables()
        subs = {v["dp"]: pa - pb, v["pa"]: pa, v["pb"]: pb}
        assert isinstance(self.params, tuple)  # __post_init__ keeps the checked (name, value) pairs
        subs.update({param_symbol(k): s.constant(v, f"{self.name}.{k}") for k, v in self.params})
        q = self.law.xreplace(subs)
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)

"""The soft hysteretic valve: dome position as its own state, the orifice between inlet and
outlet, both laws per branch of x_open (physics, Eqs. 7-15, 36-37)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from analog.circuit.elements.base import (
    Branched,
    Element,
    Flow,
    Laws,
    State,
    Switch,
    check_profile,
    checked_name,
    node_field,
    param,
)
from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE
from analog.model.params import ParameterError, ValveParams


@dataclass(frozen=True)
class Valve(Element):
    """A soft hysteretic valve from ``inlet`` to ``outlet`` (any ValveParams), dome starting at
    ``x0_mm`` (None: the rest position -h0; inside the dome's travel, ``ValveParams.travel_mm``).
    Optional schedules: ``damping`` b(t) in N s/mm (replaces the constant b) and a push:
    ``push_gain`` (1/s, 0 when not pushing) and ``push_target`` (mm), a finger holding the dome
    near the target (``laws.finger_velocity``)."""

    KIND = "valve"
    SUMMARY = "soft hysteretic valve (dome with a slit), the paper's initial or modified model"

    name: str
    inlet: str = node_field(help="node before the valve (the chamber of Eq. 14)")
    outlet: str = node_field(help="node behind the valve (atm: venting)")
    valve: ValveParams = param(unit="ValveParams", role="params", help="valve parameters (scene keys: model, set)")
    x0_mm: float | None = param(
        None,
        unit="mm",
        help="initial dome position (default -h0, the rest position); "
        "within the dome's travel, -h0 to where its spring is stretched to twice its length "
        "(docs/model.md)",
    )
    damping: Profile | None = param(
        None, unit="N s/mm profile", help="damping b(t) replacing the constant b (a damping event)"
    )
    push_gain: Profile | None = param(None, unit="1/s profile", help="gain of a finger pushing the dome (a push event)")
    push_target: Profile | None = param(None, unit="mm profile", help="where the finger holds the dome (a push event)")

    def __post_init__(self) -> None:
        checked_name(self, "inlet", "outlet")
        if self.inlet == self.outlet:
            raise ParameterError(f"{self.name}: inlet and outlet must differ")
        if self.inlet == ATMOSPHERE:
            raise ParameterError(f"{self.name}: the inlet must be a node other than atm")
        if not isinstance(self.valve, ValveParams):
            raise ParameterError(f"{self.name}.valve: expected ValveParams")
        x0 = -self.valve.h0_mm if self.x0_mm is None else self.valve.check_position(f"{self.name}.x0_mm", self.x0_mm)
        object.__setattr__(self, "x0_mm", x0)
        check_profile(self, "damping", positive=True)
        check_profile(self, "push_gain", nonneg=True)
        check_profile(self, "push_target")
        if (self.push_gain is None) != (self.push_target is None):
            raise ParameterError(f"{self.name}: a push needs both push_gain and push_target")

    @property
    def pushed(self) -> bool:
        """True when a finger may push the dome."""
        return self.push_gain is not None

    def laws(self, s):
        from analog.model import laws as lw
        from analog.model import physics as ph

        assert self.x0_mm is not None  # __post_init__ sets x0 (-h0 when not given)
        x = s.state(self.name)
        d = s.pressure(self.inlet) - s.pressure(self.outlet)
        subs = {ph.dp: d, ph.x: x}
        for field, sym in ph.parameter_fields(self.valve.piecewise):
            subs[sym] = s.constant(getattr(self.valve, field), f"{self.name}.{field}")
        if self.damping is not None:
            subs[ph.P["damping"]] = s.profile(self.damping, f"{self.name}.damping")
        closed_flow, open_flow, closed_v, open_v = _on_circuit_symbols(self.valve.piecewise, tuple(subs.items()))
        flow = Branched(self.name, closed_flow, open_flow)
        if self.pushed:
            finger = lw.finger_velocity().xreplace(
                {lw.x: x, lw.gain: s.profile(self.push_gain), lw.target: s.profile(self.push_target)}
            )
            closed_v, open_v = closed_v + finger, open_v + finger
        return Laws(
            flows=(Flow(self.inlet, self.outlet, flow),),
            states=(State(x, float(self.x0_mm), Branched(self.name, closed_v, open_v), f"x({self.name})"),),
            switch=Switch(x, float(self.valve.x_open_mm)),
            traces={f"q({self.name})": flow},
        )

    def trace_names(self):
        return (f"x({self.name})", f"q({self.name})")


@lru_cache(maxsize=256)
def _on_circuit_symbols(piecewise: bool, subs: tuple) -> tuple:
    """(closed flow, open flow, closed dome velocity, open dome velocity) of the valve's laws
    with the paper's symbols replaced by a circuit's (``subs``: (paper symbol, circuit
    expression) pairs). The parameters enter as symbols whose values the circuit keeps, so
    every valve of one kind at one place in a circuit shares these, whatever its values; the
    substitution is most of the cost of making a circuit."""
    from analog.model import physics as ph

    per_branch = {b: ph.branch_expressions(piecewise, b) for b in ph.BRANCHES}
    on_circuit = dict(subs)
    closed, opened = per_branch[ph.CLOSED], per_branch[ph.OPEN]
    return (
        closed.flow.xreplace(on_circuit),
        opened.flow.xreplace(on_circuit),
        closed.dome_velocity.xreplace(on_circuit),
        opened.dome_velocity.xreplace(on_circuit),
    )

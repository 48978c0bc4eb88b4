"""Imposed flows and pressures: the inputs of a circuit."""

from __future__ import annotations

from dataclasses import dataclass

from analog.circuit.elements.base import Element, Flow, Laws, check_profile, node_field, one_node, param
from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE
from analog.model.params import check_gauge_kpa


@dataclass(frozen=True)
class FlowSource(Element):
    """An imposed flow into ``node`` (SLPM): constant, ramp or PWL profile."""

    KIND = "flow_source"
    SUMMARY = "imposed flow into a node (a mass-flow controller), constant or over time"

    name: str
    node: str = node_field(help="node the flow enters")
    q_slpm: Profile = param(unit="SLPM profile", help="inflow Q_in: a number or [[t_s, value], ...]")

    def __post_init__(self) -> None:
        one_node(self, "a flow source into the atmosphere does nothing")
        check_profile(self, "q_slpm")

    def laws(self, s):
        return Laws(flows=(Flow(ATMOSPHERE, self.node, s.profile(self.q_slpm, f"{self.name}.q_slpm")),))


@dataclass(frozen=True)
class PressureSource(Element):
    """An imposed gauge pressure at ``node`` (kPa): constant or PWL (a regulated supply)."""

    KIND = "pressure_source"
    SUMMARY = "imposed gauge pressure at a node (a regulated supply), constant or over time"

    name: str
    node: str = node_field(help="node whose pressure is imposed")
    p_kpa: Profile = param(unit="kPa profile", help="gauge pressure: a number or [[t_s, value], ...]")

    def __post_init__(self) -> None:
        one_node(self, "the atmosphere is already at 0 kPa")
        check_profile(self, "p_kpa")
        check_gauge_kpa(f"{self.name}.p_kpa", min(v for _, v in self.p_kpa.points))

    def driven_nodes(self):
        return {self.node: self.p_kpa}

    def laws(self, s):
        return Laws()

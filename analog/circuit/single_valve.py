"""The paper's single valve as a circuit: a constant inflow Q_in into a chamber C0, vented to
the atmosphere through one valve (Eqs. 14-15)."""

from __future__ import annotations

from analog.circuit.circuit import Circuit
from analog.circuit.elements import Chamber, FlowSource, Valve
from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE, number_text
from analog.model.params import InitialState, ValveSystem

#: Node and element names of the single-valve circuit (its netlist: ``Iin``, ``Cchamber``, ``xvalve``).
CHAMBER_NODE = "chamber"
VALVE = "valve"
INFLOW = "in"


def single_valve_title(system: ValveSystem) -> str:
    """The circuit's title: model structure, Q_in (SLPM) and C0 (SLPM s/kPa)."""
    structure = "valve_modified" if system.valve.piecewise else "valve_initial"
    return (
        f"single valve, {structure}: Q_in = {number_text(system.q_in_slpm)} SLPM into C0 = "
        f"{number_text(system.c0)}, venting to atmosphere"
    )


def single_valve_circuit(system: ValveSystem, start: InitialState) -> Circuit:
    """The single valve of ``system`` from ``start`` (Delta p in kPa, x in mm) as a circuit:
    flow source ``in`` -> node ``chamber`` (chamber ``chamber``, C0) -> valve ``valve`` -> atm."""
    return Circuit(
        (
            FlowSource(INFLOW, CHAMBER_NODE, Profile.constant(system.q_in_slpm)),
            Chamber(CHAMBER_NODE, CHAMBER_NODE, system.c0),
            Valve(VALVE, CHAMBER_NODE, ATMOSPHERE, system.valve, x0_mm=start.x_mm),
        ),
        initial_kpa={CHAMBER_NODE: start.dp_kpa},
        title=single_valve_title(system),
    )

"""Fluidic circuits, back-end neutral: element kinds with their laws (one registry), profiles
over time, the circuit that validates and lays them out, and the paper's single valve as a
circuit.

Public API: ``Circuit``, every element kind of ``KINDS`` (``FlowSource``, ``PressureSource``,
``Chamber``, ``Bellows``, ``Actuator``, ``Orifice``, ``RoundOrifice``, ``Tube``, ``RoundTube``,
``Pinch``, ``Leak``, ``CheckValve``, ``Valve``, ``Custom``: a user-written law), ``KINDS``,
``Profile``, ``single_valve_circuit``. Run one with ``analog.backends.simulate.simulate``.
"""

from analog.circuit.circuit import Circuit
from analog.circuit.elements import (
    KINDS,
    Actuator,
    Bellows,
    Chamber,
    CheckValve,
    Custom,
    FlowSource,
    Leak,
    Orifice,
    Pinch,
    PressureSource,
    RoundOrifice,
    RoundTube,
    Tube,
    Valve,
)
from analog.circuit.profiles import Profile
from analog.circuit.single_valve import single_valve_circuit

__all__ = [
    "Circuit",
    "KINDS",
    "Actuator",
    "Bellows",
    "Chamber",
    "CheckValve",
    "Custom",
    "FlowSource",
    "Leak",
    "Orifice",
    "Pinch",
    "PressureSource",
    "RoundOrifice",
    "RoundTube",
    "Tube",
    "Valve",
    "Profile",
    "single_valve_circuit",
]

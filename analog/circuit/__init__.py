"""Fluidic circuits, back-end neutral: element kinds with their laws (one registry), profiles
over time, the circuit that validates and lays them out, and the paper's single valve as a
circuit.

Public API: ``Circuit``, the elements (``FlowSource``, ``PressureSource``, ``Chamber``,
``Bellows``, ``Orifice``, ``Tube``, ``Pinch``, ``Valve``, ``Custom``: a user-written law), ``KINDS``, ``Profile``,
``single_valve_circuit``. Run one with ``analog.backends.simulate.simulate``.
"""

from analog.circuit.circuit import Circuit
from analog.circuit.elements import (KINDS, Bellows, Chamber, Custom, FlowSource, Orifice, Pinch, PressureSource,
                                     Tube, Valve)
from analog.circuit.profiles import Profile
from analog.circuit.single_valve import single_valve_circuit

__all__ = ["Circuit", "KINDS", "Bellows", "Chamber", "Custom", "FlowSource", "Orifice", "Pinch", "PressureSource", "Tube",
           "Valve", "Profile", "single_valve_circuit"]

"""Fluidic circuits and scenes: an element library that yields both an ngspice netlist and a
scipy ODE from one element list, a reader for hand-written netlists, and TOML scenes.

Public API: ``Circuit``, the elements (``FlowSource``, ``PressureSource``, ``Chamber``,
``Bellows``, ``Orifice``, ``Tube``, ``Pinch``, ``Valve``), ``Profile``, ``simulate_circuit``,
``read_netlist``, ``load_scene``, ``builtin_scenes``, ``run_scene``.
"""

from .circuit import Circuit
from .elements import Bellows, Chamber, FlowSource, Orifice, Pinch, PressureSource, Tube, Valve
from .profiles import Profile
from .spice import simulate_circuit

__all__ = ["Circuit", "Bellows", "Chamber", "FlowSource", "Orifice", "Pinch", "PressureSource", "Tube",
           "Valve", "Profile", "simulate_circuit"]

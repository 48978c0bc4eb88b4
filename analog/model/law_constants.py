"""The names and plain numbers of the laws that the element kinds declare, without sympy.

The laws themselves are sympy expressions (``physics``, ``laws``, ``compressible``), built only
when a circuit's laws are; an element kind's fields, defaults and checks need only these, so
listing the kinds (``analog elements``) or making a circuit loads no symbolic algebra. The law
modules import their names from here (one definition each).
"""

from __future__ import annotations

import math

#: a valve's two branches: closed for x <= x_open, open above (``physics``)
CLOSED = "closed"
OPEN = "open"
BRANCHES = (CLOSED, OPEN)

#: the orifice's gas laws, by name; "incompressible" is the analogue's own law (``compressible``)
ORIFICE_GAS_LAWS = ("incompressible", "mean_density", "choked")
#: the gas processes of a rigid chamber given by its volume (``compressible.chamber_capacitance``)
CHAMBER_PROCESSES = ("isothermal", "adiabatic")
#: the critical pressure ratio of an ideal nozzle of air, (2/(gamma+1))^(gamma/(gamma-1))
B_IDEAL_NOZZLE = 0.528

#: a check valve's opening at its cracking pressure: "cracking" is where flow starts (the
#: datasheet meaning), taken as 1 % of the open valve's conductance (``laws.check_valve_opening``)
CRACK_OPENING = 0.01
#: where the step is half open, in widths above the cracking pressure: tanh(-CRACK_SHIFT) =
#: 2 CRACK_OPENING - 1, i.e. atanh(0.98) = 2.298 widths
CRACK_SHIFT = math.atanh(1.0 - 2.0 * CRACK_OPENING)

"""The electrical analogue: how the fluidic quantities map onto ngspice's.

=============================  ==============================  =====================================
fluidic                        electrical                      scale
=============================  ==============================  =====================================
gauge pressure at a node       node voltage (atmosphere = 0)   1 V = 1 kPa
standard flow                  branch current                  1 A = 1 SLPM
pneumatic capacitance          capacitor                       1 F = 1 SLPM*s/kPa (C0 = 0.06 F)
constant / profiled inflow     current source (DC / PWL)       1 A = 1 SLPM
valve orifice Q = c_v sqrt dp  behavioural current source      I = c_v(x) * ssqrt(V(inlet, outlet))
dome position x                voltage on a 1 F capacitor      1 V = 1 mm, ic = -h0
dome velocity dx/dt            behavioural current into it     1 A = 1 mm/s
=============================  ==============================  =====================================

With these scales every equation keeps its paper form and its paper units: ``C dV/dt = I`` is
``C0 d(dp)/dt = Q`` with C0 in SLPM*s/kPa, and the dome's ``1 F * dV/dt = I`` is Eq. 15 in mm/s.
ngspice's absolute tolerances therefore read in these units too: ABSTOL in SLPM, VNTOL in kPa
(and mm), CHGTOL in SLPM*s (see ``settings.SpiceSettings``).
"""

KPA_PER_VOLT = 1.0
SLPM_PER_AMPERE = 1.0
SLPM_S_PER_KPA_PER_FARAD = 1.0
MM_PER_VOLT = 1.0
#: Capacitance of the dome-position integrator, F: 1 F makes its voltage x in mm exactly.
DOME_CAPACITANCE_F = 1.0

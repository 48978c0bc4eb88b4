"""softvalve-analog: soft hysteretic pneumatic valves as an ngspice analogue, cross-checked
against a scipy reference ODE (van Laake, Comoretto, Overvelde, J. Fluids Struct. 2024).

Importing the package is cheap: PySpice, matplotlib and sympy load only when used.
"""

__version__ = "0.1.0"

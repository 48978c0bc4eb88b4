"""Analysis of the valve dynamics on the physics itself (never on a netlist)."""

"""Studies that compare the back ends: accuracy against time (work_precision), equivalence."""

"""Work-precision study: how much wall time buys how much accuracy, in ngspice and in scipy.

    python -m compare.work_precision [--quick] [--out compare/results]   (or: analog bench)

Every configuration of the grid (``grid.grid``) is run on every case (``compare.cases``): one warm-up
run, then ``repeats`` (>= 5) timed runs in this one process; the median wall time is the cost.
The errors (``compare.errors``) against the case's reference (``compare.reference``) come from
the warm-up run (both back ends are deterministic: every repeat returns the same numbers). For
ngspice the cost is split into netlist text + PySpice load/run/fetch (``RunStats``) against
ngspice's own "Total analysis time".

Outputs in ``--out``: ``work_precision.csv`` (one row per case and configuration),
``work_precision.png`` (error against median wall time, log-log, one curve per back end /
method / TMAX, one panel per case and metric), ``pareto.csv`` (the front of each case and
metric), ``study.json`` (references, their convergence, presets, targets, scaling). The
``--quick`` form runs a subset in well under 3 minutes and checks that each front is monotone
and that the presets of ``analog.backends.presets`` still meet their stated error.

One module per job: ``grid`` (the configurations), ``measure`` (one configuration's cost and
error, and the timings built on it), ``fronts`` (Pareto fronts), ``table`` (the CSV files),
``plot`` (the full figure), ``study`` (the run and its summary), ``cli`` (the command line);
``headline`` draws the README's figure from a finished study's table.
"""

"""The compiled back end: generated numba code per circuit structure (``codegen``), the
integrators (``kernel``: Dormand-Prince 5(4) and Rosenbrock 2(3), events, corners, turning
points), compiled once for all circuits and bound to a circuit's code (``circuit_code``), a
circuit's run (``backend``) and many points in one call (``batch``)."""

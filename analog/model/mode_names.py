"""The names of the modes and of the stretches of the equilibrium curve (``modes``), without the
numerics that find them: what the metrics of a transient name before any of that is needed."""

from __future__ import annotations

CLOSED = "closed"
REGULATION = "regulation"
SADDLE = "saddle"
#: an open steady state whose eigenvalues all have positive real part (unstable node or spiral)
UNSTABLE = "unstable"
FULLY_OPEN = "open"
#: the stretches of the equilibrium curve by position (``modes.branch_at``)
BRANCHES = (CLOSED, REGULATION, SADDLE, FULLY_OPEN)
#: the modes of a steady state with its stability (``modes.state_mode``)
STATE_MODES = (CLOSED, REGULATION, SADDLE, UNSTABLE, FULLY_OPEN)

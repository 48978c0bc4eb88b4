"""The names of the modes and of the stretches of the equilibrium curve (``modes``), and where the
stretches lie (``ModeBounds``, ``branch_in``), without the numerics that find them: what the
metrics of a transient name before any of that is needed, and what a compiled map reads from
the bounds it kept (``analysis.kept_bounds``)."""

from __future__ import annotations

from dataclasses import dataclass, fields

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


def bounds_fields(valve) -> tuple[tuple[str, object], ...]:
    """(name, value) of each field of a ``ValveParams`` that its ``ModeBounds`` depend on: all
    but the damping, which Eq. 19 does not read (a sweep over b or Q_in has one search)."""
    return tuple((f.name, getattr(valve, f.name)) for f in fields(valve) if f.name != "damping")


@dataclass(frozen=True)
class ModeBounds:
    """Where the stretches of the equilibrium curve lie along x (mm): closed up to
    ``x_open_mm``; the saddle stretch (dQ_eq/dx < 0) strictly between ``saddle_start_mm``
    (x+_fold, or x_open when the maximum is at the jump) and ``saddle_end_mm`` (x-_fold);
    fully open from ``open_start_mm``, the open curve's pressure minimum x-_snap (Sec. 4.1);
    regulation on the rest of (x_open, x-_snap). ``by_folds`` is False when Q_eq(x) has no
    folds: then there is no saddle stretch and both of its ends are x-_snap."""

    x_open_mm: float
    saddle_start_mm: float
    saddle_end_mm: float
    open_start_mm: float
    by_folds: bool

    @property
    def regulation_end_mm(self) -> float:
        """The end of the regulation stretch that starts at x_open (mm): x+_fold, or x-_snap
        without folds (the branch of Eq. 35 and Fig. 7)."""
        return self.saddle_start_mm

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(self.__dict__, regulation_end_mm=self.regulation_end_mm)


def branch_in(b: ModeBounds, x_mm: float) -> str:
    """``modes.branch_at`` on a valve's ``modes.mode_bounds`` already found (a map names many
    rows of one valve: one search of its bounds)."""
    if x_mm <= b.x_open_mm:
        return CLOSED
    if x_mm >= b.open_start_mm:
        return FULLY_OPEN
    return SADDLE if b.saddle_start_mm < x_mm < b.saddle_end_mm else REGULATION

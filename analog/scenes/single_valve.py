"""The start states of the paper's single valve (``--start closed|equilibrium``)."""

from __future__ import annotations

from analog.model.params import InitialState, ParameterError, ValveSystem

#: Relative offset of Delta p from the equilibrium for ``--start equilibrium``: "just beside"
#: it, so the run shows the equilibrium attracting rather than sitting on it.
EQUILIBRIUM_OFFSET = 1e-3
STARTS = ("closed", "equilibrium")


def start_state(
    system: ValveSystem, kind: str = "closed", dp0_kpa: float | None = None, x0_mm: float | None = None
) -> InitialState:
    """Initial state: ``closed`` (dp = 0, x = -h0), ``equilibrium`` (just beside the stable
    open equilibrium for this Q_in; ParameterError if none), either overridden by dp0 (kPa)
    and x0 (mm)."""
    if kind == "closed":
        base = InitialState.closed(system.valve)
    elif kind == "equilibrium":
        from analog.analysis.equilibria import stable_open_equilibrium

        eq = stable_open_equilibrium(system)
        base = InitialState(eq.dp_kpa * (1 + EQUILIBRIUM_OFFSET), eq.x_mm)
    else:
        raise ParameterError(f"start: expected one of {STARTS}, got {kind!r}")
    return InitialState(base.dp_kpa if dp0_kpa is None else dp0_kpa, base.x_mm if x0_mm is None else x0_mm)

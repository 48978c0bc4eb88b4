"""One entry point for both back ends, and the start states of the CLI."""

from __future__ import annotations

from .params import InitialState, ParameterError, ValveSystem, _check
from .result import Result
from .settings import ScipySettings, SpiceSettings

BACKENDS = ("spice", "scipy")
#: Relative offset of Delta p from the equilibrium for ``--start equilibrium``: "just beside"
#: it, so the run shows the equilibrium attracting rather than sitting on it.
EQUILIBRIUM_OFFSET = 1e-3


def start_state(system: ValveSystem, kind: str = "closed", dp0_kpa: float | None = None,
                x0_mm: float | None = None) -> InitialState:
    """Initial state: ``closed`` (dp = 0, x = -h0), ``equilibrium`` (just beside the stable
    open equilibrium for this Q_in; ParameterError if none), either overridden by dp0/x0."""
    if kind == "closed":
        base = InitialState.closed(system.valve)
    elif kind == "equilibrium":
        from .analysis.equilibria import stable_open_equilibrium
        eq = stable_open_equilibrium(system)
        base = InitialState(eq.dp_kpa * (1 + EQUILIBRIUM_OFFSET), eq.x_mm)
    else:
        raise ParameterError(f"start: expected 'closed' or 'equilibrium', got {kind!r}")
    return InitialState(base.dp_kpa if dp0_kpa is None else dp0_kpa,
                        base.x_mm if x0_mm is None else x0_mm)


def simulate(system: ValveSystem, start: InitialState, duration_s: float, backend: str,
             spice: SpiceSettings = SpiceSettings(), scipy: ScipySettings = ScipySettings()) -> Result:
    """Run one back end (``spice`` or ``scipy``) for ``duration_s`` seconds. ngspice's
    "timestep too small" is retried along the ladder of ``retry.retry_ladder`` before it is
    reported."""
    duration_s = _check("duration_s", duration_s, positive=True)
    if backend == "spice":
        from .backend_spice import simulate_spice
        from .retry import run_with_retry
        return run_with_retry(lambda s: simulate_spice(system, start, duration_s, s), spice)
    if backend == "scipy":
        from .backend_scipy import simulate_scipy
        return simulate_scipy(system, start, duration_s, scipy)
    raise ParameterError(f"backend: expected one of {BACKENDS}, got {backend!r}")

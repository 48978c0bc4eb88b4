"""Design quantities (Secs. 4.2 and 6): the safe maximum inflow Q-_reg(rho) of Eq. 38, the cusp
psi_cusp below which regulation and the fully open state cannot coexist, and the mode-existence
map of Fig. 17D (which of oscillation, regulation and fully open exist at each Q_in).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analog.model import physics as ph
from analog.model.numeric import ValveFunctions
from analog.model.params import ValveParams, ValveSystem
from analog.model import modes
from analog.analysis.equilibria import equilibria
from analog.analysis.nullclines import folds


def q_reg_minus_closed_form(valve: ValveParams) -> float:
    """Eq. 38 as printed: Q-_reg = rho c_i sqrt(p_S(x_open)), SLPM, with p_S on the open side
    of x_open (for the modified model the soft, shifted curve)."""
    fns = ValveFunctions(valve)
    p = fns.scalar(ph.OPEN)["spring_pressure"](0.0, valve.x_open_mm, *fns.args)
    return valve.rho * valve.c_i * math.sqrt(p)


def q_reg_minus(valve: ValveParams) -> float:
    """Q-_reg from the physics: the flow of the equilibrium curve at x_open+ (Eq. 19 with the
    Eq. 37 conductance). Below it no regulation equilibrium exists (Sec. 6), SLPM."""
    return folds(valve).q_reg_minus_slpm


def psi_cusp(
    valve: ValveParams,
    refit: Callable[[ValveParams], ValveParams] | None = None,
    lo: float = 0.01,
    hi: float = 10.0,
    rel_tol: float = 1e-4,
) -> float:
    """The psi (1/mm) at which the two folds of the equilibrium curve merge: above it some
    inflows have both a regulation and a fully open equilibrium, below it none (Sec. 4.2).

    ``refit`` maps the valve with a trial psi to the valve with its conductance refitted to
    data (the paper refits c_i and s_inf for each psi; see ``fitting.refit_for``); without it
    c_i and s_inf stay fixed.
    """

    def coexist(psi: float) -> bool:
        v = valve.with_overrides(psi_per_mm=psi)
        if refit is not None:
            v = refit(v)
        return folds(v).coexistence

    if coexist(lo) or not coexist(hi):
        raise ValueError(f"psi_cusp: coexistence must be absent at psi = {lo} and present at {hi}")
    while hi / lo > 1 + rel_tol:
        mid = math.sqrt(lo * hi)
        if coexist(mid):
            hi = mid
        else:
            lo = mid
    return math.sqrt(lo * hi)


@dataclass(frozen=True)
class ModeRow:
    """Which modes exist at one inflow (SLPM): a stable regulation equilibrium, a stable fully
    open equilibrium, a stable limit cycle (oscillation); with their pressures (kPa)."""

    q_in_slpm: float
    regulation: bool
    open: bool
    oscillation: bool
    dp_regulation_kpa: float | None
    dp_open_kpa: float | None

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(self.__dict__)


def classify_equilibria(system: ValveSystem):
    """(regulation, fully open) stable equilibria of the system, either None: the stable
    equilibria on the regulation and fully open branches of ``model.modes`` (split at the
    folds Q+/Q- of Eq. 19; the saddles between them are neither)."""
    reg = opn = None
    for e in equilibria(system):
        if not e.stable:
            continue
        if e.branch == modes.REGULATION and reg is None:
            reg = e
        elif e.branch == modes.FULLY_OPEN:
            opn = e
    return reg, opn


def mode_map(system: ValveSystem, q_values, with_cycles: bool = True) -> list[ModeRow]:
    """Fig. 17D for one design: for each Q_in the modes that exist, from the analysis
    (equilibria and their stability; a stable cycle from the section's top orbit)."""
    from analog.analysis.bifurcation import stable_cycle_exists

    rows = []
    for q in q_values:
        s = ValveSystem(system.valve, float(q), system.c0)
        reg, opn = classify_equilibria(s)
        osc = False
        if with_cycles and float(q) > 0:
            osc = stable_cycle_exists(s)
        rows.append(
            ModeRow(
                float(q),
                reg is not None,
                opn is not None,
                osc,
                None if reg is None else reg.dp_kpa,
                None if opn is None else opn.dp_kpa,
            )
        )
    return rows


def ranges_of(rows: list[ModeRow], mode: str) -> list[tuple[float, float]]:
    """Contiguous Q_in intervals (grid values, SLPM) where ``mode`` exists."""
    out: list[tuple[float, float]] = []
    start: float | None = None
    prev = math.nan  # set by every row before it is read
    for r in rows:
        on = getattr(r, mode)
        if on and start is None:
            start = r.q_in_slpm
        if not on and start is not None:
            out.append((start, prev))
            start = None
        prev = r.q_in_slpm
    if start is not None:
        out.append((start, prev))
    return out


def simulated_modes(system: ValveSystem, backend: str = "scipy", duration_s: float = 20.0) -> dict:
    """Modes reached in transient simulations at the system's Q_in: from the closed start
    (oscillation or fully open) and from beside the regulation equilibrium, when there is one.
    Returns {"closed_start": mode, "regulation_start": mode or None}."""
    from analog.results.metrics import compute_metrics
    from analog.model.params import InitialState
    from analog.backends.simulate import simulate_valve

    out: dict[str, str | None] = {}
    r = simulate_valve(system, InitialState.closed(system.valve), duration_s, backend)
    out["closed_start"] = compute_metrics(r, system.valve).mode
    reg, _ = classify_equilibria(system)
    if reg is None:
        out["regulation_start"] = None
    else:
        start = InitialState(reg.dp_kpa * 1.001, reg.x_mm)
        r = simulate_valve(system, start, duration_s, backend)
        out["regulation_start"] = compute_metrics(r, system.valve).mode
    return out


def q_reg_line(valve: ValveParams, rhos) -> tuple[np.ndarray, np.ndarray]:
    """Q-_reg for each rho (Fig. 16C): (rho, Q-_reg SLPM) arrays."""
    rhos = np.asarray(list(rhos), float)
    return rhos, np.array([q_reg_minus(valve.with_overrides(rho=float(r))) for r in rhos])

"""The outputs of the sensitivity analysis (``sensitivity.py``): for each, its symbol and unit,
how it is computed from a system (b_min, psi_cusp, the folds Q+/Q-, Q-_reg, the fold of limit
cycles, the period, the regulation pressure), the operating point the paper gives it and the
parameters it does not depend on."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analog.model.modes import REGULATION, folds
from analog.model.params import ParameterError, ValveParams, ValveSystem
from analog.model.vocabulary import with_values
from analog.analysis.bifurcation import cycle_fold, stable_cycle_exists
from analog.analysis.design import psi_cusp
from analog.analysis.equilibria import equilibria
from analog.analysis.inflow import stable_cycle
from analog.analysis.sensitivity_points import OUTPUT_POINTS
from analog.analysis.stability import regulation_damping
from analog.analysis.trajectory import FlowSettings


def _b_min(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    try:
        b = regulation_damping(system).b_min
    except ParameterError:  # no open equilibrium at this Q_in
        return math.nan
    return b if math.isfinite(b) else math.nan


#: psi (1/mm) so small that c_v is linear in x over the dome's travel: coexistence there means
#: it holds for every psi, and psi_cusp is reported as 0 (the folds never merge)
PSI_FLOOR = 1e-6


def cusp_of(valve: ValveParams, refit=None) -> float:
    """psi_cusp (1/mm) of ``design.psi_cusp`` to 1e-9 relative; 0 when regulation and fully
    open coexist down to PSI_FLOOR (no cusp), NaN when they do not coexist even at 100 /mm."""
    low = valve.with_overrides(psi_per_mm=PSI_FLOOR)
    if folds(refit(low) if refit else low).coexistence:
        return 0.0
    try:  # tight: the derivatives difference values a few per cent apart
        return psi_cusp(valve, refit, lo=PSI_FLOOR, hi=100.0, rel_tol=1e-9)
    except ValueError:  # no coexistence even at 100 /mm
        return math.nan


def _psi_cusp(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return cusp_of(system.valve)


@functools.lru_cache(maxsize=1)
def _example_refit():
    from analog.analysis.fitting import EXAMPLE_CSV, load_csv, refit_for

    return refit_for(load_csv(EXAMPLE_CSV))


def _psi_cusp_refit(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return cusp_of(system.valve, _example_refit())


def _fold(attr: str):
    def compute(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
        v = getattr(folds(system.valve), attr)
        return math.nan if v is None else float(v)

    return compute


def _dp_regulation(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return next((e.dp_kpa for e in equilibria(system) if e.branch == REGULATION), math.nan)


def _period(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    c = stable_cycle(system, settings)
    return math.nan if c is None else float(c.period_s)


def lpc_damping(
    system: ValveSystem, settings: FlowSettings = FlowSettings(), guess: float | None = None, rel_tol: float = 1e-5
) -> float:
    """The damping b (N s/mm) above which the stable cycle is gone (the fold of limit cycles of
    Fig. 14): ``bifurcation.cycle_fold`` on a bracket around ``guess`` (x/ 1.2, widened), or
    from a scan of b = 1..1e5 without one; NaN when no such b is found."""

    def exists(b: float) -> bool:
        return stable_cycle_exists(with_values(system, {"damping": b}), settings)

    if guess is None or not math.isfinite(guess):
        bs = np.geomspace(1.0, 1e5, 16)
        flags = [exists(float(b)) for b in bs]
        i = next((k for k in range(len(bs) - 1) if flags[k] and not flags[k + 1]), None)
        if i is None:
            return math.nan
        lo, hi = float(bs[i]), float(bs[i + 1])
    else:
        lo, hi = guess / 1.2, guess * 1.2
        for _ in range(4):
            if exists(lo):
                break
            lo /= 1.5
        else:
            return math.nan
        for _ in range(4):
            if not exists(hi):
                break
            hi *= 1.5
        else:
            return math.nan
    return float(cycle_fold(system, "damping", lo, hi, settings, rel_tol))


def _lpc(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return lpc_damping(system, settings, hint)


@dataclass(frozen=True)
class Output:
    """One output of the analysis: its symbol and unit, how it is computed (system, flow
    settings, the nominal value as a hint -> value), the operating point the paper gives it
    (used where the command line leaves it open), the parameters it does not depend on (left
    out of the default set), whether it costs integrations, and the paper's value if it has one."""

    name: str
    symbol: str
    unit: str
    meaning: str
    compute: Callable[[ValveSystem, FlowSettings, float | None], float]
    point: dict
    ignores: frozenset
    costly: bool = False
    paper: float | None = None
    paper_says: str = ""


_EQ19 = frozenset({"damping", "c0", "q_in_slpm"})  # the curve of Eq. 19 has no b, C0 or Q_in
OUTPUTS: dict[str, Output] = {
    o.name: o
    for o in (
        Output(
            "b_min",
            "b_min",
            "N s/mm",
            "minimum stabilising damping of the regulation equilibrium (Eq. 35)",
            _b_min,
            OUTPUT_POINTS["b_min"],
            frozenset({"damping"}),
            paper=1230.0,
            paper_says="1230 N s/mm at psi = 10, Q_in = 15 (Sec. 4.3)",
        ),
        Output(
            "psi_cusp",
            "psi_cusp",
            "1/mm",
            "psi below which regulation and fully open cannot coexist (Sec. 4.2; "
            "0 where they coexist at every psi), c_i and s_inf kept",
            _psi_cusp,
            OUTPUT_POINTS["psi_cusp"],
            _EQ19 | {"psi_per_mm"},
            paper=0.22,
            paper_says="psi_cusp ~ 0.22 /mm (Sec. 4.2, c_i and s_inf refitted per psi)",
        ),
        Output(
            "psi_cusp_refit",
            "psi_cusp",
            "1/mm",
            "psi_cusp with c_i and s_inf refitted at each psi to the "
            "example open-state data (the Fig. 3 power law), as the paper refits to its measurements",
            _psi_cusp_refit,
            OUTPUT_POINTS["psi_cusp_refit"],
            _EQ19 | {"psi_per_mm", "c_i", "s_inf"},
            paper=0.22,
            paper_says="psi_cusp ~ 0.22 /mm (Sec. 4.2, c_i and s_inf refitted per psi)",
        ),
        Output(
            "q_plus",
            "Q+_fold",
            "SLPM",
            "local maximum of Q_eq(x), end of regulation (Eq. 19)",
            _fold("q_plus_slpm"),
            OUTPUT_POINTS["q_plus"],
            _EQ19,
        ),
        Output(
            "q_minus",
            "Q-_fold",
            "SLPM",
            "local minimum of Q_eq(x), start of the fully open state (Eq. 19)",
            _fold("q_minus_slpm"),
            OUTPUT_POINTS["q_minus"],
            _EQ19,
            paper_says="the fully open state starts around Q_in ~ 18 SLPM (Sec. 4.1, initial model)",
        ),
        Output(
            "q_reg_minus",
            "Q-_reg",
            "SLPM",
            "lowest inflow with an open equilibrium (Eq. 38)",
            _fold("q_reg_minus_slpm"),
            OUTPUT_POINTS["q_reg_minus"],
            _EQ19,
        ),
        Output(
            "lpc",
            "b_LPC",
            "N s/mm",
            "damping at the fold of limit cycles (Fig. 14)",
            _lpc,
            OUTPUT_POINTS["lpc"],
            frozenset({"damping"}),
            costly=True,
            paper=220.0,
            paper_says="b ~ 220 N s/mm at Q_in = 15 (Sec. 5.2)",
        ),
        Output(
            "period",
            "T",
            "s",
            "period of the stable limit cycle (oscillation mode)",
            _period,
            OUTPUT_POINTS["period"],
            frozenset(),
            costly=True,
        ),
        Output(
            "dp_regulation",
            "dp_reg",
            "kPa",
            "pressure of the regulation equilibrium (Eq. 19)",
            _dp_regulation,
            OUTPUT_POINTS["dp_regulation"],
            frozenset({"damping", "c0"}),
            paper_says="regulation from ~25 kPa at low flow to ~40 kPa at high flow (Sec. 4)",
        ),
    )
}


def output_named(name: str) -> Output:
    """The Output called ``name``, or ParameterError listing the known ones."""
    try:
        return OUTPUTS[name]
    except KeyError:
        raise ParameterError(f"output: unknown output {name!r}; known: {sorted(OUTPUTS)}") from None

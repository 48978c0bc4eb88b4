"""Solver presets ``fast``, ``balanced``, ``accurate`` for ``analog simulate --preset``.

Each preset is the cheapest configuration of the work-precision study (``compare/work_precision.py``,
``analog bench``) whose error on the oscillator case (initial model, Q_in = 4 SLPM, b = 20,
judged over 5..10 s) is at most the preset's stated error, for each back end. The error is the
worst of the relative errors of the period and of the per-cycle Delta p peak and trough against
a DOP853 rtol 1e-13 reference. The measured figures below come from the command in
``MEASURED_BY``; ``analog bench --quick`` re-measures them and fails when a preset no longer
meets its stated error.
"""

from __future__ import annotations

from dataclasses import dataclass

from analog.model.params import ParameterError
from analog.backends.settings import CompiledSettings, ScipySettings, SpiceSettings

#: The command whose output (compare/results/study.json, presets.csv) the figures come from.
MEASURED_BY = "python -m compare.work_precision   (equivalently: analog bench); figures from its presets.csv"


@dataclass(frozen=True)
class SolverPreset:
    """Settings for the three back ends, the error they are stated to meet (relative, worst of period
    and peaks on the oscillator case) and what the study measured: error and median wall time
    (s, of 5 runs after a warm-up) of a 10 s run, on a shared 2-core machine on 2026-12-16
    (ratios travel, seconds less: the same ngspice point took 0.115 s and 0.366 s in two full
    runs of the study; see docs/accuracy.md)."""

    name: str
    spice: SpiceSettings
    scipy: ScipySettings
    compiled: CompiledSettings
    stated_error: float
    spice_error: float
    spice_wall_s: float
    scipy_error: float
    scipy_wall_s: float
    compiled_error: float
    compiled_wall_s: float


PRESETS: dict[str, SolverPreset] = {
    "fast": SolverPreset(
        "fast",
        SpiceSettings(reltol=1e-5, method="trap", tstep_s=1e-3, tmax_s=1e-2),
        ScipySettings(method="LSODA", rtol=1e-4, atol=1e-6),
        CompiledSettings(rtol=1e-3, atol=1e-5),
        stated_error=1e-2, spice_error=0.006367, spice_wall_s=0.04786,
        scipy_error=0.001508, scipy_wall_s=0.0406,
        compiled_error=0.005581, compiled_wall_s=0.0019),
    "balanced": SolverPreset(
        "balanced",
        SpiceSettings(reltol=1e-7, method="trap", tstep_s=1e-3, tmax_s=1e-2),
        ScipySettings(method="LSODA", rtol=1e-5, atol=1e-7),
        CompiledSettings(rtol=1e-4, atol=1e-6),
        stated_error=1e-3, spice_error=0.0003386, spice_wall_s=0.109,
        scipy_error=0.0002596, scipy_wall_s=0.05335,
        compiled_error=0.000442, compiled_wall_s=0.002088),
    "accurate": SolverPreset(
        "accurate",
        SpiceSettings(reltol=1e-8, method="trap", tstep_s=1e-3, tmax_s=1e-2),
        ScipySettings(method="LSODA", rtol=1e-6, atol=1e-8),
        CompiledSettings(rtol=1e-6, atol=1e-8),
        stated_error=1e-4, spice_error=6.84e-05, spice_wall_s=0.2129,
        scipy_error=5.171e-05, scipy_wall_s=0.0703,
        compiled_error=3.778e-06, compiled_wall_s=0.00311),
}


#: What plain ``ngspice -b`` takes for an option a netlist does not set, so that a hand-written
#: netlist runs in the spice back end as it runs there (the netlist reader starts from these):
#: the ngspice manual's "Simulator Variables (.options)" gives RELTOL 1e-3, ABSTOL 1 pA, VNTOL
#: 1 uV, CHGTOL 1e-14, METHOD trapezoidal, MAXORD 2; TMAX is ngspice's own when ``.tran`` gives
#: none (None: not written). Measured on ngspice 39: a valve deck with these written out and the
#: same deck without ``.options`` give the same ``.meas`` results to the last digit.
NGSPICE_DEFAULTS = SpiceSettings(reltol=1e-3, abstol=1e-12, vntol=1e-6, chgtol=1e-14, method="trap",
                                 tmax_s=None, maxord=2)


def solver_preset(name: str) -> SolverPreset:
    """The named preset; ParameterError naming the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError(f"preset: unknown solver preset {name!r}; known: {sorted(PRESETS)}") from None

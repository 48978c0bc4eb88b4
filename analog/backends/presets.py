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

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from analog.model.params import ParameterError
from analog.backends.settings import CompiledSettings, ScipySettings, SpiceSettings

#: The command whose output (compare/results/study.json, presets.csv) the figures come from.
MEASURED_BY = "python -m compare.work_precision   (equivalently: analog bench); figures from its presets.csv"

#: the presets, in order, and the error each is stated to meet (relative, worst of period and
#: peaks on the oscillator case)
STATED_ERRORS = {"fast": 1e-2, "balanced": 1e-3, "accurate": 1e-4}


@dataclass(frozen=True)
class PresetEntry:
    """One back end's settings in one preset and what the study measured: error and median wall
    time (s, of 5 runs after a warm-up) of a 10 s run, on a shared 2-core machine on 2026-12-16
    (ratios travel, seconds less: the same ngspice point took 0.115 s and 0.366 s in two full
    runs of the study; see docs/accuracy.md)."""

    settings: Any
    error: float
    wall_s: float


@dataclass(frozen=True)
class SolverPreset:
    """One preset: its name, the error it is stated to meet and, per back end (the registry's
    name), its settings and measured figures (``entries``)."""

    name: str
    stated_error: float
    entries: Mapping[str, PresetEntry]

    @property
    def settings(self) -> dict[str, Any]:
        """Back end -> its settings in this preset (the mapping ``simulate`` takes)."""
        return {b: e.settings for b, e in self.entries.items()}

    def settings_for(self, backends: Iterable[str]) -> dict[str, Any]:
        """The settings of ``backends`` in this preset; ParameterError for a back end it has none for."""
        missing = [b for b in backends if b not in self.entries]
        if missing:
            raise ParameterError(
                f"preset: {self.name!r} has no measured settings for back end(s) {missing}; "
                f"it has {sorted(self.entries)}"
            )
        return self.settings


# Each back end's presets, the tables its registry record names (``Backend.presets``).
SPICE = {
    "fast": PresetEntry(SpiceSettings(reltol=1e-5, method="trap", tstep_s=1e-3, tmax_s=1e-2), 0.006367, 0.04786),
    "balanced": PresetEntry(SpiceSettings(reltol=1e-7, method="trap", tstep_s=1e-3, tmax_s=1e-2), 0.0003386, 0.109),
    "accurate": PresetEntry(SpiceSettings(reltol=1e-8, method="trap", tstep_s=1e-3, tmax_s=1e-2), 6.84e-05, 0.2129),
}
SCIPY = {
    "fast": PresetEntry(ScipySettings(method="LSODA", rtol=1e-4, atol=1e-6), 0.001508, 0.0406),
    "balanced": PresetEntry(ScipySettings(method="LSODA", rtol=1e-5, atol=1e-7), 0.0002596, 0.05335),
    "accurate": PresetEntry(ScipySettings(method="LSODA", rtol=1e-6, atol=1e-8), 5.171e-05, 0.0703),
}
COMPILED = {
    "fast": PresetEntry(CompiledSettings(rtol=1e-3, atol=1e-5), 0.005581, 0.0019),
    "balanced": PresetEntry(CompiledSettings(rtol=1e-4, atol=1e-6), 0.000442, 0.002088),
    "accurate": PresetEntry(CompiledSettings(rtol=1e-6, atol=1e-8), 3.778e-06, 0.00311),
}


def presets() -> dict[str, SolverPreset]:
    """Preset name -> the preset, gathered from every registered back end's table (in the order
    of ``STATED_ERRORS``; a back end without presets is in none)."""
    from analog.backends import registry

    tables = {
        name: registry.load(path) for name in registry.names() if (path := registry.backend(name).presets) is not None
    }
    return {
        p: SolverPreset(p, stated, {b: t[p] for b, t in tables.items() if p in t})
        for p, stated in STATED_ERRORS.items()
    }


#: What plain ``ngspice -b`` takes for an option a netlist does not set, so that a hand-written
#: netlist runs in the spice back end as it runs there (the netlist reader starts from these):
#: the ngspice manual's "Simulator Variables (.options)" gives RELTOL 1e-3, ABSTOL 1 pA, VNTOL
#: 1 uV, CHGTOL 1e-14, METHOD trapezoidal, MAXORD 2; TMAX is ngspice's own when ``.tran`` gives
#: none (None: not written). Measured on ngspice 39: a valve deck with these written out and the
#: same deck without ``.options`` give the same ``.meas`` results to the last digit.
NGSPICE_DEFAULTS = SpiceSettings(
    reltol=1e-3, abstol=1e-12, vntol=1e-6, chgtol=1e-14, method="trap", tmax_s=None, maxord=2
)


def solver_preset(name: str) -> SolverPreset:
    """The named preset; ParameterError naming the known ones otherwise."""
    try:
        return presets()[name]
    except KeyError:
        raise ParameterError(f"preset: unknown solver preset {name!r}; known: {sorted(STATED_ERRORS)}") from None

"""Many runs in one process: memory stays flat and every run equals a fresh process's run.

PySpice's own shared runner never removes circuits, so memory grows about 13 MB a run
(PySpice issues 246 and 373); ``NgspiceSession`` runs ``destroy all`` and ``remcirc`` after each
run. The memory budget is 20 MB over 1000 runs, i.e. 20 kB a run; the short form holds
200 runs to the same budget per run.
"""

from __future__ import annotations

import numpy as np
import psutil
import pytest

from analog.backends.isolation import Worker
from analog.model.params import ValveSystem, preset
from analog.backends.settings import SpiceSettings
from analog.backends.simulate import simulate_valve
from analog.scenes.single_valve import start_state

#: The memory budget: 20 MB of RSS growth over 1000 runs, pro rata for shorter forms.
BUDGET_BYTES_PER_RUN = 20e6 / 1000
#: Runs before the baseline is taken: the first run loads libngspice and its code pages.
WARMUP_RUNS = 2
#: Loose, fast settings: memory and repeatability, not accuracy, are under test.
FAST = SpiceSettings(reltol=1e-3, tstep_s=1e-2, tmax_s=None)


def _cases():
    """Distinct circuits taken in turn, so that state left over from one would change the next:
    the initial oscillator, the modified model from both starts, a stiff-damping variant."""
    out = []
    for model, q_in, damping, start in (
        ("initial", 4.0, 20.0, "closed"),
        ("modified", 15.0, 20.0, "closed"),
        ("modified", 15.0, 20.0, "equilibrium"),
        ("initial", 8.0, 200.0, "closed"),
    ):
        system = ValveSystem(preset(model, damping=damping), q_in)
        out.append((system, start_state(system, start)))
    return out


def _fresh_references(cases, duration_s, settings):
    """Each case run once, each in a new worker process (nothing run before it)."""
    refs = []
    for system, start in cases:
        with Worker(timeout_s=120.0) as fresh:
            refs.append(
                simulate_valve(
                    system, start, duration_s, "spice", isolate=True, settings={"spice": settings}, worker=fresh
                ).raise_for_status()
            )
    return refs


def _study(n_runs: int, duration_s: float, settings: SpiceSettings) -> tuple[float, int]:
    """Run ``n_runs`` transients in this process, cycling through the cases; check each against
    its fresh-process reference; return (RSS growth after warm-up in bytes, runs compared)."""
    cases = _cases()
    refs = _fresh_references(cases, duration_s, settings)
    proc = psutil.Process()
    baseline = None
    for i in range(n_runs):
        if i == WARMUP_RUNS:
            baseline = proc.memory_info().rss
        system, start = cases[i % len(cases)]
        r = simulate_valve(system, start, duration_s, "spice", settings={"spice": settings}).raise_for_status()
        ref = refs[i % len(cases)]
        # ngspice is deterministic: any state carried over from an earlier run shows as a difference.
        for name in ("t_s", "dp_kpa", "x_mm", "q_out_slpm"):
            assert np.array_equal(getattr(r, name), getattr(ref, name)), f"run {i}: {name} differs from a fresh process"
    return proc.memory_info().rss - baseline, n_runs


@pytest.mark.spice
def test_200_short_runs_stay_flat_and_equal_fresh_runs():
    growth, n = _study(200, 3.0, FAST)
    assert growth < BUDGET_BYTES_PER_RUN * (n - WARMUP_RUNS), f"RSS grew {growth / 1e6:.2f} MB over {n} runs"


@pytest.mark.slow
def test_1000_oscillator_runs_grow_less_than_20_mb():
    growth, n = _study(1000, 30.0, FAST)
    assert growth < 20e6, f"RSS grew {growth / 1e6:.2f} MB over {n} runs"

"""What to do when ngspice stops with "timestep too small": a fixed, documented retry ladder.

ngspice gives up a transient when its step control shrinks the step below its minimum (about
1e-9 of TMAX) without converging, typically at a sharp event: here the snap-through of the dome
or the jump of the spring law and the conductance at x = x_open (Eqs. 36-37). The ladder tries,
in order, the settings that cure that in practice, each at most once:

1. the requested settings;
2. ``method=gear`` (if the request was trapezoidal): trapezoidal integration rings on a jump,
   Gear's backward differences damp it;
3. a ten times smaller TMAX (TSTEP if no TMAX was given), with gear: the step control then
   approaches the jump from smaller steps instead of jumping over it and backing off;
4. a ten times looser RELTOL (at most 1e-3) on top of 3: less Newton work per step near the jump.

Only the "timestep too small" failure is retried: any other ngspice error (a refused netlist, a
singular matrix) is a mistake in the input and is reported at once. The Run of the attempt
that succeeded says what was retried in ``stats["retries"]``; when every rung fails, the
failed Run's message lists each attempt and says what to change.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import replace

from analog.backends.result import Run, failed
from analog.backends.settings import SpiceSettings

#: ngspice's own words for the failure this policy retries (ngspice 39 to 44).
TIMESTEP_TOO_SMALL = re.compile(r"time\s*step too small|timestep too small", re.I)
#: Factor by which rung 3 divides TMAX, and rung 4 multiplies RELTOL.
TMAX_FACTOR = 10.0
RELTOL_FACTOR = 10.0
#: RELTOL is never loosened beyond this by the ladder (errors of 1e-3 and worse are useless here).
RELTOL_CEILING = 1e-3


def is_timestep_too_small(result: Run) -> bool:
    """True when a failed Run carries ngspice's "timestep too small" message."""
    return (not result.ok) and bool(TIMESTEP_TOO_SMALL.search(result.message or ""))


def retry_ladder(settings: SpiceSettings) -> list[tuple[str, SpiceSettings]]:
    """The attempts, in order, as (what changed, settings); duplicates are dropped."""
    gear = replace(settings, method="gear")
    tmax = (settings.tmax_s if settings.tmax_s is not None else settings.tstep_s) / TMAX_FACTOR
    small = replace(gear, tmax_s=tmax, tstep_s=min(settings.tstep_s, tmax))
    loose = replace(small, reltol=min(RELTOL_CEILING, max(settings.reltol, settings.reltol * RELTOL_FACTOR)))
    rungs = [
        ("requested settings", settings),
        ("method=gear", gear),
        (f"method=gear, tmax={tmax:g} s", small),
        (f"method=gear, tmax={tmax:g} s, reltol={loose.reltol:g}", loose),
    ]
    out, seen = [], set()
    for label, s in rungs:
        if s not in seen:
            seen.add(s)
            out.append((label, s))
    return out


def run_with_retry(run: Callable[[SpiceSettings], Run], settings: SpiceSettings) -> Run:
    """Run ``run(settings)``; on "timestep too small" walk the ladder of ``retry_ladder``.

    Returns the first successful Run, with ``stats["retries"]`` listing the failed attempts
    (empty when the first one succeeded) and ``stats["settings_used"]`` the rung that worked;
    or a failed Run whose message names every attempt and what to change.
    """
    attempts: list[str] = []
    wall = 0.0
    last: Run | None = None
    for label, s in retry_ladder(settings):
        result = run(s)
        wall += result.wall_s
        if result.ok:
            stats = dict(result.stats, retries=list(attempts), settings_used=label)
            return replace(result, stats=stats, wall_s=wall)
        last = result
        first_line = (result.message or "").strip().splitlines()[0] if result.message else "no message"
        attempts.append(f"{label}: {first_line}")
        if not is_timestep_too_small(result):
            break  # not a step-control failure: retrying other settings would hide the real error
    assert last is not None
    if is_timestep_too_small(last):
        advice = (
            "ngspice could not step past a sharp event even with gear and a smaller TMAX; "
            "try the scipy back end (it locates x_open exactly), a smaller --tmax, "
            "or a larger sqrt_eps_kpa / damping"
        )
    else:
        advice = "this is not a step-size failure; check the netlist and parameters"
    message = f"{advice}. Attempts: " + " | ".join(attempts)
    return failed(last.backend, message, wall, last.netlist, valves=last.valves, retries=attempts)


def run_spice(
    circuit,
    duration_s: float,
    settings: SpiceSettings,
    saves: Sequence[str] | None,
    *,
    lean: bool = True,
    measures: Sequence[str] = (),
    progress=None,
) -> Run:
    """The spice back end's run (the registry's entry): ``backend.simulate_spice`` of the circuit
    for ``duration_s`` seconds along the retry ladder (``run_with_retry``)."""
    from analog.backends.spice.backend import simulate_spice  # loads the netlist writer and ngspice

    return run_with_retry(
        lambda s: simulate_spice(circuit, duration_s, s, saves, lean=lean, measures=measures, progress=progress),
        settings,
    )

"""``periodic_orbit(circuit)``: the periodic orbit of any circuit, found from a transient and
refined by shooting (``shooting.py``), with its Floquet multipliers and the valves' timing
(``cycle_timing.py``). Failure is a result (``status``, ``message``), never an exception.

The guess: the circuit runs from its start for ``transient_s`` (inputs frozen at
``t_inputs_s``). In the second half of that run, the valve that opens the fewest times (at
least twice) carries the section, at half-way between its x_open and the lowest peak of its
openings there; the state at the last upward crossing of that level is the guess, and the
period is the time back to the most recent earlier crossing whose state agrees with it to
``REPEAT_TOL`` of each state's range (a cycle may cross the section more than once: in the
sequencer v1 opens twice per period).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from analog.analysis.cycle_timing import CycleTiming, cycle_timing
from analog.analysis.shooting import SHOOTING_SETTINGS, Section, ShootingError, ShootingProblem, floquet, newton
from analog.backends.settings import CompiledSettings
from analog.circuit.circuit import Circuit
from analog.model.params import ParameterError

#: kernel settings of the guessing transient (the guess needs no more: Newton refines it)
TRANSIENT_SETTINGS = CompiledSettings(rtol=1e-8, atol=1e-10)
#: two section crossings belong to the same phase of the cycle when their states agree to
#: this fraction of each state's range over the window
REPEAT_TOL = 1e-2
#: the most section crossings a period may hold
MAX_CROSSINGS = 8
#: statuses of a PeriodicOrbit
STATUSES = ("ok", "no-cycle", "not-periodic", "not-converged", "failed")


@dataclass(frozen=True)
class Guess:
    """A start for Newton: state y0 on the section (kPa, mm, in ``state_names`` order), period
    (s), the section, and how many section crossings a period holds."""

    y0: np.ndarray
    period_s: float
    section: Section
    crossings: int = 1


@dataclass(frozen=True)
class PeriodicOrbit:
    """A circuit's periodic orbit (or why there is none: ``status`` not ``ok``, ``message``).

    ``period_s`` (s); ``section`` the Poincare section and ``state`` the state there by name (kPa,
    mm); ``multipliers`` the nontrivial Floquet multipliers (largest modulus first),
    ``trivial_multiplier`` the one along the flow (1 in exact arithmetic), ``multiplier_error``
    the finite differences' error estimate at their relative step ``fd_rel_step``; ``stable``;
    ``residual`` max |y(T) - y0| (kPa, mm);
    ``timing`` the valves' and nodes' timing; the kernel work (``kernel_runs``, ``kernel_steps``
    accepted plus rejected) and wall time (s); ``transient_period_s`` the transient's estimate;
    ``y0`` the state on the section as an array (for continuation)."""

    status: str
    message: str
    period_s: float = float("nan")
    section: Section | None = None
    state: dict = field(default_factory=dict)
    multipliers: tuple = ()
    trivial_multiplier: complex = complex("nan")
    multiplier_error: float = float("nan")
    fd_rel_step: float = float("nan")
    stable: bool | None = None
    residual: float = float("nan")
    newton_iterations: int = 0
    condition: float = float("nan")
    timing: CycleTiming | None = None
    transient_period_s: float = float("nan")
    kernel_runs: int = 0
    kernel_steps: int = 0
    wall_s: float = 0.0
    y0: np.ndarray | None = field(default=None, repr=False, compare=False)

    def as_dict(self) -> dict:
        """JSON-safe: plain floats, complex multipliers as {re, im, abs}."""

        def cx(z):
            return {"re": float(z.real), "im": float(z.imag), "abs": float(abs(z))}

        return {
            "status": self.status,
            "message": self.message,
            "period_s": float(self.period_s),
            "section": None
            if self.section is None
            else {"valve": self.section.valve, "level_mm": float(self.section.level_mm)},
            "state": {k: float(v) for k, v in self.state.items()},
            "multipliers": [cx(z) for z in self.multipliers],
            "trivial_multiplier": cx(self.trivial_multiplier),
            "multiplier_error": float(self.multiplier_error),
            "fd_rel_step": float(self.fd_rel_step),
            "stable": self.stable,
            "residual": float(self.residual),
            "newton_iterations": int(self.newton_iterations),
            "condition": float(self.condition),
            "timing": None if self.timing is None else self.timing.as_dict(),
            "transient_period_s": float(self.transient_period_s),
            "kernel_runs": int(self.kernel_runs),
            "kernel_steps": int(self.kernel_steps),
            "wall_s": float(self.wall_s),
        }


def _openings(t, x, x_open):
    """(indices a with x[a] <= x_open < x[a+1], peak x of each opening until it closes)."""
    is_open = x > x_open
    ups = np.flatnonzero(~is_open[:-1] & is_open[1:])
    peaks = []
    for a in ups:
        rest = np.flatnonzero(~is_open[a + 1 :])
        if len(rest):  # closed again inside the window
            peaks.append(float(x[a + 1 : a + 1 + rest[0]].max()))
    return ups, peaks


def _at_level(t, y, i, level):
    """(times, states) where y[i] crosses ``level`` upward, linearly interpolated."""
    x = y[i]
    idx = np.flatnonzero((x[:-1] < level) & (x[1:] >= level))
    w = (level - x[idx]) / (x[idx + 1] - x[idx])
    return t[idx] + w * (t[idx + 1] - t[idx]), (y[:, idx] + w * (y[:, idx + 1] - y[:, idx])).T


def transient_guess(problem: ShootingProblem, transient_s: float, valve: str | None = None):
    """A Guess from a transient of ``transient_s`` s from the circuit's start, or (status,
    message) when it shows no cycle; see the module docstring."""
    try:
        t, y = problem.run(problem.y_start, transient_s, settings=TRANSIENT_SETTINGS)
    except ShootingError as exc:
        return "failed", f"the transient failed: {exc}"
    w = t >= 0.5 * transient_s
    tw, yw = t[w], y[:, w]
    counts = {}
    for v, i, xo in zip(problem.valve_names, problem.switch_index, problem.x_open_mm):
        ups, peaks = _openings(tw, yw[i], xo)
        if len(ups) >= 2 and peaks:
            counts[v] = (len(ups), min(peaks))
    if valve is not None:
        counts = {valve: counts[valve]} if valve in counts else {}
    if not counts:
        ends = ", ".join(
            f"{v} {'open' if y[i, -1] > xo else 'closed'} at x = {y[i, -1]:.4g} mm"
            for v, i, xo in zip(problem.valve_names, problem.switch_index, problem.x_open_mm)
        )
        who = f"{valve} does" if valve is not None else "no valve does"
        return "no-cycle", (
            f"the transient settles: {who} not open and close twice in the last "
            f"{0.5 * transient_s:g} s of {transient_s:g} s ({ends})"
        )
    ref = min(counts, key=lambda v: counts[v][0])
    j = problem.valve_names.index(ref)
    level = problem.x_open_mm[j] + 0.5 * (counts[ref][1] - problem.x_open_mm[j])
    section = problem.section(ref, level)
    times, states = _at_level(tw, yw, section.index, level)
    span = np.maximum(yw.max(axis=1) - yw.min(axis=1), 1e-12)
    for m in range(1, min(MAX_CROSSINGS, len(times) - 1) + 1):
        if np.max(np.abs(states[-1] - states[-1 - m]) / span) < REPEAT_TOL:
            return Guess(states[-1], float(times[-1] - times[-1 - m]), section, m)
    return "not-periodic", (
        f"the transient is not periodic yet: {ref}'s section crossings do not repeat "
        f"within {MAX_CROSSINGS} crossings in the last {0.5 * transient_s:g} s (longer transient?)"
    )


def periodic_orbit(
    circuit: Circuit,
    guess: Guess | PeriodicOrbit | None = None,
    *,
    transient_s: float = 30.0,
    t_inputs_s: float | None = None,
    valve: str | None = None,
    settings: CompiledSettings = SHOOTING_SETTINGS,
    max_iter: int = 12,
) -> PeriodicOrbit:
    """The periodic orbit of ``circuit`` with its inputs frozen at ``t_inputs_s`` (default: the
    end of the transient): from ``guess`` (a Guess, or a PeriodicOrbit of a nearby circuit of the
    same structure) or, without one, from a transient of ``transient_s`` s (``valve`` picks
    the section's valve). A circuit without a valve, or an unknown ``valve``, is a
    ParameterError; everything else that goes wrong is a PeriodicOrbit with its status."""
    t_wall = time.perf_counter()
    problem = ShootingProblem(circuit, transient_s if t_inputs_s is None else t_inputs_s, settings)
    if valve is not None and valve not in problem.valve_names:
        raise ParameterError(f"--valve: the circuit has no valve {valve!r} (it has {', '.join(problem.valve_names)})")
    transient_period = float("nan")
    if isinstance(guess, PeriodicOrbit):
        if guess.y0 is None:
            return PeriodicOrbit("failed", f"the guess has no orbit (its status: {guess.status})")
        assert guess.section is not None  # an orbit with a state (status ok) has its section
        guess = Guess(guess.y0, guess.period_s, guess.section)
    if guess is None:
        found = transient_guess(problem, transient_s, valve)
        if not isinstance(found, Guess):
            return _done(PeriodicOrbit(*found), problem, t_wall)
        guess, transient_period = found, found.period_s
    sec = guess.section
    res = newton(problem, guess.y0, guess.period_s, sec, max_iter=max_iter)
    if not res.converged:
        return _done(
            PeriodicOrbit(
                "not-converged",
                res.message,
                res.period_s,
                sec,
                residual=res.residual,
                newton_iterations=res.iterations,
                condition=res.condition,
                transient_period_s=transient_period,
            ),
            problem,
            t_wall,
        )
    try:
        fl = floquet(problem, res.y0, res.period_s)
        t, y = problem.run(res.y0, res.period_s)
    except ShootingError as exc:
        return _done(PeriodicOrbit("failed", f"after Newton converged: {exc}", res.period_s, sec), problem, t_wall)
    timing = cycle_timing(
        t, y, problem.state_names, problem.valve_names, problem.switch_index, problem.x_open_mm, sec.valve
    )
    orbit = PeriodicOrbit(
        "ok",
        res.message,
        float(res.period_s),
        sec,
        {n: float(v) for n, v in zip(problem.state_names, res.y0)},
        fl.multipliers,
        fl.trivial,
        fl.error,
        fl.rel_step,
        fl.stable,
        res.residual,
        res.iterations,
        res.condition,
        timing,
        transient_period,
        y0=np.array(res.y0),
    )
    return _done(orbit, problem, t_wall)


def _done(orbit: PeriodicOrbit, problem: ShootingProblem, t_wall: float) -> PeriodicOrbit:
    """``orbit`` with the kernel work and the wall time filled in."""
    from dataclasses import replace

    return replace(orbit, kernel_runs=problem.runs, kernel_steps=problem.steps, wall_s=time.perf_counter() - t_wall)

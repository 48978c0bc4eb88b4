"""The one integrator loop of every scipy run: segments between input corners and x_open events.

A segment ends at the next corner of any input (``Circuit.breakpoints``: PWL sources, damping,
push and pinch schedules) or where a valve's dome crosses x_open (one terminal event per
valve). At a crossing the integration restarts exactly on the boundary with that valve on its
other branch, so the jumps of Eqs. 36/37 are crossed exactly; at a corner it restarts with the
same state, so no step straddles a kink. Guards:

- chatter: more than ``MAX_ZENO`` consecutive zero-length segments at x_open end the run as
  ``failed`` with a message (the dome sits on a repelling boundary);
- bracketing: the event root finder (brentq on the step's dense output) raises ``ValueError``
  when the dense output disagrees in sign with the step ends (a grazing crossing). The segment
  is retried from the same state with a capped step (``BRACKET_RETRY_STEPS`` steps over the
  segment, then 100x more), so other step ends bracket the crossing; only when that fails too
  the run fails;
- grazing: a crossing that enters and leaves the other side of x_open inside one step (the
  step ends on the same side) is found on the step's dense output (``grazing``) and ends the
  segment like any other crossing; a cheap test on the step's end values and slopes skips
  every step that cannot reach x_open;
- non-finite states end the run as ``failed``.

Each segment drives a ``solve_ivp`` method (its ``OdeSolver`` class: LSODA, RK45, ...) by hand
(``_segment``), with ``solve_ivp``'s own rules: the same solver arguments, an event active when
its function changes sign in its direction between step ends, the crossing found by brentq on
the step's dense output with ``solve_ivp``'s tolerances, the earliest terminal crossing ending
the segment at (t_event, sol(t_event)). So the numbers are ``solve_ivp``'s, bit for bit
(tests/test_scipy_loop.py), except where this loop stops at a grazing crossing that
``solve_ivp`` steps over. Why by hand: ``solve_ivp``'s generic per-step event check (numpy
arrays of a few elements, ``find_active_events``) and bookkeeping cost more than the Fortran
LSODA step itself here; the x_open events are just a state minus a constant, checked in plain
Python (docs/benchmarks/scipy_speed.md).

The phase-plane analysis keeps its own integrator (``analysis/trajectory.py``): it runs
backward in time, stops on lines of the phase plane and slides along x_open (Filippov), none
of which a transient needs.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, OdeSolution, Radau
from scipy.optimize import brentq

from analog.backends.ode.assemble import CircuitOde
from analog.backends.ode.grazing import EVENT_XTOL, grazing_time, may_graze
from analog.backends.result import FAILED, OK
from analog.backends.settings import ScipySettings
from analog.model import physics as ph

#: Consecutive zero-length segments after which the run is declared chattering at x_open.
MAX_ZENO = 50
#: Step caps of the bracketing retry: the segment length over these numbers of steps.
BRACKET_RETRY_STEPS = (1e3, 1e5)
USES_JACOBIAN = ("Radau", "BDF", "LSODA")
#: ``solve_ivp``'s methods by name (``ScipySettings.method``).
SOLVERS = {"RK23": RK23, "RK45": RK45, "DOP853": DOP853, "Radau": Radau, "BDF": BDF, "LSODA": LSODA}
#: scipy >= 1.12 evaluates the multistep methods' OdeSolution on the step after a breakpoint
#: (``alt_segment``), as ``solve_ivp`` asks for BDF and LSODA; older scipy has no such option.
_ALT_SEGMENT = "alt_segment" in inspect.signature(OdeSolution).parameters


@dataclass
class Integration:
    """Raw output: every accepted point (t in s, y = states x points), the dense interpolant
    and start time of each segment (when asked for), solver counts, status and message."""

    t: np.ndarray
    y: np.ndarray
    segments: list = field(default_factory=list)
    bounds: np.ndarray = field(default_factory=lambda: np.empty(0))
    counts: dict = field(default_factory=dict)
    status: str = OK
    message: str = ""


@dataclass
class Segment:
    """One segment's output, as ``solve_ivp`` would give it: the points after the start (t in s,
    y arrays), the OdeSolution (dense output asked for, else None), ``fired`` (index of the
    event that ended it, or None), ``failed`` (the solver's message, or None) and the counts."""

    t: list
    y: list
    sol: OdeSolution | None
    fired: int | None
    failed: str | None
    nfev: int
    njev: int
    nlu: int


#: steps between two progress reports inside a long segment
PROGRESS_STEPS = 2000
#: ``Segment.failed`` of a segment stopped by the step bound
TOO_MANY_STEPS = "max_steps"


def _slope_reader(solver, rhs):
    """k -> dy_k/dt (per s) at the solver's current point, as cheaply as the method allows:
    the explicit Runge-Kutta methods and Radau keep f there; LSODA's Nordsieck array holds h y'
    (the array its dense output is built from); otherwise one more evaluation."""
    if isinstance(solver, LSODA):
        integrator, n = solver._lsoda_solver._integrator, solver.n

        def lsoda_slope(k):
            rwork = integrator.rwork
            return float(rwork[20 + n + k] / rwork[11])

        return lsoda_slope
    if hasattr(solver, "f"):
        return lambda k: float(solver.f[k])
    return lambda k: float(rhs(solver.t, solver.y)[k])


def _segment(
    rhs,
    jac,
    t0: float,
    t_stop: float,
    y0: np.ndarray,
    settings: ScipySettings,
    events: list[tuple[int, float, float]],
    dense_output: bool,
    max_step: float,
    steps_left: float = np.inf,
    tick=None,
) -> Segment:
    """Integrate from t0 to t_stop (s), ending at the first terminal event; ``events`` are
    (state index k, x_open, direction +1/-1): the event function is y[k] - x_open, active when it
    goes from <= 0 to >= 0 (direction +1) or from >= 0 to <= 0 (-1) between step ends. Raises
    ``ValueError`` where ``solve_ivp`` would (a crossing brentq cannot bracket). After
    ``steps_left`` steps it stops with ``failed = TOO_MANY_STEPS``; ``tick(t)`` is called every
    ``PROGRESS_STEPS`` steps."""
    method = SOLVERS[settings.method]
    kwargs = {"jac": jac} if settings.use_jacobian and settings.method in USES_JACOBIAN else {}
    t0, t_stop = float(t0), float(t_stop)
    solver = method(
        rhs, t0, y0, t_stop, vectorized=False, rtol=settings.rtol, atol=settings.atol, max_step=max_step, **kwargs
    )
    ts, ys, interpolants = [t0], [y0], []
    g = [y0[k] - xo for k, xo, _ in events]
    slope = _slope_reader(solver, rhs)
    f0 = rhs(t0, y0) if events else None
    s_old = [] if f0 is None else [float(f0[k]) for k, _, _ in events]
    fired = failed = None
    n_steps = 0
    while True:
        if n_steps >= steps_left:
            failed = TOO_MANY_STEPS
            break
        n_steps += 1
        if tick is not None and n_steps % PROGRESS_STEPS == 0:
            tick(solver.t)
        message = solver.step()
        if solver.status == "failed":
            failed = message
            break
        t, y = solver.t, solver.y
        sol = solver.dense_output() if dense_output else None
        if dense_output:
            interpolants.append(sol)
        g_new = [y[k] - xo for k, xo, _ in events]
        s_new = [slope(k) for k, _, _ in events]
        active = [
            i
            for i, (a, b, (_, _, d)) in enumerate(zip(g, g_new, events))
            if (d > 0 and a <= 0 <= b) or (d < 0 and a >= 0 >= b)
        ]
        roots = []
        if active:
            if sol is None:
                sol = solver.dense_output()
            roots = [
                brentq(
                    lambda tt, k=events[i][0], xo=events[i][1], sol=sol: sol(tt)[k] - xo,
                    solver.t_old,
                    t,
                    xtol=EVENT_XTOL,
                    rtol=EVENT_XTOL,
                )
                for i in active
            ]
        # grazing: both ends on the branch's side, the dome across x_open and back inside the step
        for i, (k, xo, d) in enumerate(events):
            if i not in active and may_graze(g[i], g_new[i], s_old[i], s_new[i], t - solver.t_old, d):
                if sol is None:
                    sol = solver.dense_output()
                t_graze = grazing_time(sol, solver.t_old, t, k, xo, d)
                if t_graze is not None:
                    active.append(i)
                    roots.append(t_graze)
        if active:
            first = int(np.argsort(roots)[0])  # every event is terminal: the earliest one ends it
            fired, t = active[first], roots[first]
            assert sol is not None  # made where an event was found
            y = sol(t)
        g, s_old = g_new, s_new
        if len(ts) > 1 and ts[-1] == t and dense_output:
            interpolants.pop()  # a zero-length last step (solve_ivp drops it likewise)
        else:
            ts.append(t)
            ys.append(y)
        if fired is not None or solver.status == "finished":
            break
    dense = None
    if dense_output:
        alt = {"alt_segment": method in (BDF, LSODA)} if _ALT_SEGMENT else {}
        dense = OdeSolution(ts, interpolants, **alt)
    return Segment(ts[1:], ys[1:], dense, fired, failed, solver.nfev, solver.njev, solver.nlu)


def integrate(
    ode: CircuitOde,
    duration_s: float,
    settings: ScipySettings = ScipySettings(),
    dense_output: bool = False,
    progress=None,
) -> Integration:
    """Integrate ``ode`` from its y0 over [0, duration_s] s (see the module docstring);
    ``progress`` is called with the fraction of ``duration_s`` done after each segment."""
    branches = ode.initial_branches()
    stops = [t for t in ode.circuit.breakpoints(duration_s)] + [duration_s]
    counts = {"nfev": 0, "njev": 0, "nlu": 0, "events": 0, "segments": 0, "bracket_retries": 0}
    ts, ys = [0.0], [ode.y0.copy()]
    segments, bounds = [], []
    t, y = 0.0, ode.y0.copy()
    status, message, zeno = OK, "", 0
    cap = settings.max_step_s or np.inf
    n_valves = len(ode.valve_names)
    tick = None if progress is None else (lambda tt: progress(tt / duration_s))

    while t < duration_s:
        t_stop = next(s for s in stops if s > t)
        rhs, jac = ode.functions(branches)
        events = [
            (ode.switch_index[j], ode.x_open_mm[j], 1.0 if branches[j] == ph.CLOSED else -1.0) for j in range(n_valves)
        ]
        seg = None
        for steps in (None,) + BRACKET_RETRY_STEPS:
            step = cap if steps is None else min(cap, (t_stop - t) / steps)
            try:
                seg = _segment(
                    rhs, jac, t, t_stop, y, settings, events, dense_output, step, settings.max_steps - len(ts) + 1, tick
                )
                break
            except ValueError as exc:  # the x_open event could not be bracketed
                counts["bracket_retries"] += 1
                last_error = exc
        if seg is None:
            status = FAILED
            message = (
                f"solve_ivp ({settings.method}) could not locate an x_open crossing near "
                f"t = {t:.6g} s even with a capped step ({last_error}); tighten rtol or "
                "perturb the start off x_open"
            )
            break
        counts["segments"] += 1
        counts["nfev"] += int(seg.nfev)
        counts["njev"] += int(seg.njev)
        counts["nlu"] += int(seg.nlu)
        ts += seg.t
        ys += seg.y
        if dense_output:
            segments.append(seg.sol)
            bounds.append(t)
        t_start = t
        if seg.failed == TOO_MANY_STEPS:
            status = FAILED
            message = (
                f"the scipy run took more than max_steps = {settings.max_steps} steps and stopped at "
                f"t = {ts[-1]:.6g} s of {duration_s:g} s; shorten the run, loosen rtol or raise "
                "max_steps (--max-steps, or max_steps in a scene's [solver.scipy])"
            )
            break
        if seg.failed is not None:
            status = FAILED
            message = f"solve_ivp ({settings.method}) failed at t = {ts[-1]:.6g} s: {seg.failed}"
            break
        if seg.t:
            t, y = float(seg.t[-1]), np.array(seg.y[-1], dtype=float)
        if progress is not None:
            progress(t / duration_s)
        if seg.fired is not None:  # crossed x_open: restart exactly on the boundary, other branch
            j = seg.fired
            branches = list(branches)
            counts["events"] += 1
            y[ode.switch_index[j]] = ode.x_open_mm[j]
            branches[j] = ph.OPEN if branches[j] == ph.CLOSED else ph.CLOSED
            short = len(seg.t) <= 1 and t - t_start < 1e-12 * max(1.0, t)
            zeno = zeno + 1 if short else 0
            if zeno > MAX_ZENO:
                status = FAILED
                message = (
                    f"the dome of {ode.valve_names[j]} chatters at x_open near t = {t:.6g} s "
                    f"({MAX_ZENO} zero-length segments); perturb the start or change damping"
                )
                break
        if not np.all(np.isfinite(y)):
            status, message = FAILED, f"non-finite state in the scipy solution at t = {t:.6g} s"
            break
    return Integration(
        np.array(ts, dtype=float),
        np.ascontiguousarray(np.array(ys, dtype=float).T),
        segments,
        np.array(bounds),
        counts,
        status,
        message,
    )

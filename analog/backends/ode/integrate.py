"""The one integrator loop of every scipy run: segments between input corners and x_open events.

A segment ends at the next corner of any input (``Circuit.breakpoints``: PWL sources, damping,
push and pinch schedules) or where a valve's dome crosses x_open (one terminal event per
valve). At a crossing the integration restarts exactly on the boundary with that valve on its
other branch, so the jumps of Eqs. 36/37 are crossed exactly; at a corner it restarts with the
same state, so no step straddles a kink. Guards:

- chatter: more than ``MAX_ZENO`` consecutive zero-length segments at x_open end the run as
  ``failed`` with a message (the dome sits on a repelling boundary);
- bracketing: ``solve_ivp``'s event root finder raises ``ValueError`` when its dense output
  disagrees in sign with the step ends (a grazing crossing). The segment is retried from the
  same state with a capped step (``BRACKET_RETRY_STEPS`` steps over the segment, then 100x
  more), so other step ends bracket the crossing; only when that fails too the run fails;
- non-finite states end the run as ``failed``.

The phase-plane analysis keeps its own integrator (``analysis/trajectory.py``): it runs
backward in time, stops on lines of the phase plane and slides along x_open (Filippov), none
of which a transient needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from analog.backends.ode.assemble import CircuitOde
from analog.backends.result import FAILED, OK
from analog.backends.settings import ScipySettings
from analog.model import physics as ph

#: Consecutive zero-length segments after which the run is declared chattering at x_open.
MAX_ZENO = 50
#: Step caps of the bracketing retry: the segment length over these numbers of steps.
BRACKET_RETRY_STEPS = (1e3, 1e5)
USES_JACOBIAN = ("Radau", "BDF", "LSODA")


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


def _solve(rhs, jac, t, t_stop, y, settings, events, dense_output, max_step):
    kwargs = {"jac": jac} if settings.use_jacobian and settings.method in USES_JACOBIAN else {}
    return solve_ivp(rhs, (t, t_stop), y, method=settings.method, rtol=settings.rtol, atol=settings.atol,
                     events=events or None, dense_output=dense_output, max_step=max_step, **kwargs)


def integrate(ode: CircuitOde, duration_s: float, settings: ScipySettings = ScipySettings(),
              dense_output: bool = False, progress=None) -> Integration:
    """Integrate ``ode`` from its y0 over [0, duration_s] s (see the module docstring);
    ``progress`` is called with the fraction of ``duration_s`` done after each segment."""
    branches = ode.initial_branches()
    stops = [t for t in ode.circuit.breakpoints(duration_s)] + [duration_s]
    counts = {"nfev": 0, "njev": 0, "nlu": 0, "events": 0, "segments": 0, "bracket_retries": 0}
    ts, ys = [np.array([0.0])], [ode.y0[:, None]]
    segments, bounds = [], []
    t, y = 0.0, ode.y0.copy()
    status, message, zeno = OK, "", 0
    cap = settings.max_step_s or np.inf
    n_valves = len(ode.valve_names)

    def make_event(j, branch):
        k, xo = ode.switch_index[j], ode.x_open_mm[j]

        def event(tt, yy):
            return yy[k] - xo
        event.terminal = True
        event.direction = 1.0 if branch == ph.CLOSED else -1.0
        return event

    while t < duration_s:
        t_stop = next(s for s in stops if s > t)
        rhs, jac = ode.functions(branches)
        events = [make_event(j, branches[j]) for j in range(n_valves)]
        sol = None
        for attempt, steps in enumerate((None,) + BRACKET_RETRY_STEPS):
            step = cap if steps is None else min(cap, (t_stop - t) / steps)
            try:
                sol = _solve(rhs, jac, t, t_stop, y, settings, events, dense_output, step)
                break
            except ValueError as exc:  # the x_open event could not be bracketed
                counts["bracket_retries"] += 1
                last_error = exc
        if sol is None:
            status = FAILED
            message = (f"solve_ivp ({settings.method}) could not locate an x_open crossing near "
                       f"t = {t:.6g} s even with a capped step ({last_error}); tighten rtol or "
                       "perturb the start off x_open")
            break
        counts["segments"] += 1
        for key in ("nfev", "njev", "nlu"):
            counts[key] += int(getattr(sol, key, 0))
        ts.append(sol.t[1:])
        ys.append(sol.y[:, 1:])
        if dense_output and sol.sol is not None:
            segments.append(sol.sol)
            bounds.append(t)
        if sol.status == -1:
            status, message = FAILED, f"solve_ivp ({settings.method}) failed at t = {sol.t[-1]:.6g} s: {sol.message}"
            break
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if progress is not None:
            progress(t / duration_s)
        if sol.status == 1:  # crossed x_open: restart exactly on the boundary, other branch
            fired = [j for j, te in enumerate(sol.t_events) if len(te) and te[-1] == sol.t[-1]]
            if not fired:
                fired = [int(np.argmin([abs(y[ode.switch_index[j]] - ode.x_open_mm[j]) for j in range(n_valves)]))]
            branches = list(branches)
            for j in fired:
                counts["events"] += 1
                y[ode.switch_index[j]] = ode.x_open_mm[j]
                branches[j] = ph.OPEN if branches[j] == ph.CLOSED else ph.CLOSED
            short = len(sol.t) <= 2 and sol.t[-1] - sol.t[0] < 1e-12 * max(1.0, t)
            zeno = zeno + 1 if short else 0
            if zeno > MAX_ZENO:
                status = FAILED
                names = ", ".join(ode.valve_names[j] for j in fired)
                message = (f"the dome of {names} chatters at x_open near t = {t:.6g} s ({MAX_ZENO} "
                           "zero-length segments); perturb the start or change damping")
                break
        if not np.all(np.isfinite(y)):
            status, message = FAILED, f"non-finite state in the scipy solution at t = {t:.6g} s"
            break
    return Integration(np.concatenate(ts), np.concatenate(ys, axis=1), segments, np.array(bounds),
                       counts, status, message)

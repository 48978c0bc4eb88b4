"""scipy back end of a circuit: the ODE assembled from the element stamps, integrated with
``solve_ivp`` segment by segment.

A segment ends at the next corner of any input (``Circuit.breakpoints``: PWL sources, damping
and push schedules, pinch schedules) or at an x_open crossing of any valve (one terminal event
per valve). At a crossing the integration restarts exactly on the boundary with that valve on
its other branch, as the single-valve back end does, so the jumps of Eqs. 36/37 are crossed
exactly; at a corner it restarts with the same state, so no step straddles a kink.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from .. import physics as ph
from ..backend_scipy import MAX_ZENO
from ..params import ParameterError
from ..result import FAILED, OK
from ..settings import ScipySettings
from . import laws
from .circuit import Circuit
from .names import ATMOSPHERE
from .result import CircuitResult, failed_circuit


def assemble(circuit: Circuit, lean: bool = True):
    """The right-hand side f(t, y, branches) -> dy/dt, the initial state y0 and the layout.

    y = [pressures of ``circuit.state_nodes()`` (kPa) ..., dome positions of the valves (mm)].
    dp/dt of a node = (sum of flows into it) / C(p), with C(p) summed from the elements'
    (c0, c1) contributions through ``laws.bellows_capacitance``.
    """
    layout = circuit.layout()
    ctx = circuit.context(lean)
    states = circuit.state_nodes()
    n = len(states)
    driven = sorted(circuit.driven().items())
    n_p = 1 + n + len(driven)
    cap_law = laws.compiled("bellows")
    caps = [[(c0, c1) for e in circuit.elements for node, c0, c1 in e.capacitances() if node == s] for s in states]
    stamps = [s for s in (e.compile(layout, ctx) for e in circuit.elements) if s is not None]
    y0 = [ctx.p0(s) for s in states]
    for e in circuit.elements:
        y0 += e.initial_states()

    def rhs(t, y, branches):
        p = [0.0] * n_p
        p[1:n + 1] = y[:n]
        for j, (_, prof) in enumerate(driven):
            p[n + 1 + j] = prof(t)
        net = [0.0] * n_p
        dy = [0.0] * len(y)
        for stamp in stamps:
            stamp(t, p, y, net, dy, branches)
        for k in range(n):
            pk = p[k + 1]
            c = 0.0
            for c0, c1 in caps[k]:
                c += cap_law(pk, c0, c1)
            if not c > 0:
                raise ParameterError(f"node {states[k]}: capacitance {c} <= 0 at p = {pk} kPa")
            dy[k] = net[k + 1] / c
        return dy

    return rhs, np.array(y0, float), layout


def simulate_circuit_scipy(circuit: Circuit, duration_s: float, settings: ScipySettings = ScipySettings(),
                           saves=None, *, lean: bool = True) -> CircuitResult:
    """Integrate the circuit for ``duration_s`` seconds; returns the requested traces."""
    t_wall = time.perf_counter()
    saves = circuit.check_saves(circuit.default_saves() if saves is None else saves)
    rhs, y0, layout = assemble(circuit, lean)
    valves = circuit.valves
    x_idx = [layout.state_index[v.name] for v in valves]
    x_open = [v.valve.x_open_mm for v in valves]
    branches = [ph.OPEN if y0[k] > xo else ph.CLOSED for k, xo in zip(x_idx, x_open)]
    # A dome starting exactly on x_open takes the branch it moves into (an event at the start
    # of a segment is never seen: solve_ivp needs a sign change).
    dy0 = rhs(0.0, y0, branches)
    for j, (k, xo) in enumerate(zip(x_idx, x_open)):
        if y0[k] == xo and dy0[k] > 0:
            branches[j] = ph.OPEN
    stops = circuit.breakpoints(duration_s) + [duration_s]
    counts = {"nfev": 0, "njev": 0, "nlu": 0, "events": 0, "segments": 0}
    ts, ys = [np.array([0.0])], [y0[:, None]]
    t, y = 0.0, y0.copy()
    status, message, zeno = OK, "", 0

    def make_event(j):
        k, xo = x_idx[j], x_open[j]

        def event(tt, yy, *_):
            return yy[k] - xo
        event.terminal = True
        event.direction = 1.0 if branches[j] == ph.CLOSED else -1.0
        return event

    while t < duration_s:
        t_stop = next(s for s in stops if s > t)
        events = [make_event(j) for j in range(len(valves))]
        sol = solve_ivp(rhs, (t, t_stop), y, method=settings.method, rtol=settings.rtol, atol=settings.atol,
                        events=events or None, args=(branches,), max_step=settings.max_step_s or np.inf)
        counts["segments"] += 1
        for key in ("nfev", "njev", "nlu"):
            counts[key] += int(getattr(sol, key, 0))
        ts.append(sol.t[1:])
        ys.append(sol.y[:, 1:])
        if sol.status == -1:
            status, message = FAILED, f"solve_ivp ({settings.method}) failed at t = {sol.t[-1]:.6g} s: {sol.message}"
            break
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:
            fired = [j for j, te in enumerate(sol.t_events) if len(te) and te[-1] == sol.t[-1]]
            for j in fired or [int(np.argmin([abs(y[x_idx[j]] - x_open[j]) for j in range(len(valves))]))]:
                counts["events"] += 1
                y[x_idx[j]] = x_open[j]
                branches[j] = ph.OPEN if branches[j] == ph.CLOSED else ph.CLOSED
            short = len(sol.t) <= 2 and sol.t[-1] - sol.t[0] < 1e-12 * max(1.0, t)
            zeno = zeno + 1 if short else 0
            if zeno > MAX_ZENO:
                status = FAILED
                message = (f"a dome chatters at x_open near t = {t:.6g} s ({MAX_ZENO} zero-length segments)")
                break
    t_all = np.concatenate(ts)
    y_all = np.concatenate(ys, axis=1)
    wall = time.perf_counter() - t_wall
    counts["steps"] = len(t_all) - 1
    if not np.all(np.isfinite(y_all)):
        return failed_circuit("scipy", "non-finite state in the scipy solution", wall, **counts)
    traces = _traces(circuit, layout, t_all, y_all, saves)
    wall = time.perf_counter() - t_wall
    return CircuitResult("scipy", t_all, traces, wall, status, message, counts)


def _traces(circuit: Circuit, layout, t, y, saves) -> dict:
    states = circuit.state_nodes()
    driven = circuit.driven()

    def p_of(node):
        if node == ATMOSPHERE:
            return np.zeros_like(t)
        if node in driven:
            prof = driven[node]
            return np.interp(t, prof._t, prof._v)
        return y[states.index(node)]

    out = {}
    everything = {}
    for name in saves:
        if name.startswith("p("):
            out[name] = p_of(name[2:-1])
        elif name.startswith("x("):
            out[name] = y[layout.state_index[name[2:-1]]]
        else:
            if not everything:
                for e in circuit.elements:
                    k = layout.state_index.get(e.name)
                    everything.update(e.trace_flows(t, p_of, None if k is None else y[k:k + e.n_states]))
            out[name] = everything[name]
    return out

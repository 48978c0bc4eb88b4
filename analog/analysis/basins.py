"""Basins of attraction: which attractor each start of a grid ends on, for any circuit.

A grid spans two states of a circuit (``p(node)`` in kPa, ``x(valve)`` in mm; for the single
valve its start flags ``dp0`` and ``x0``), the other states held at the circuit's own start,
the inputs frozen at one time (as ``analyze equilibria CIRCUIT`` freezes them). Every cell is
one point of a compiled batch (``backends/compiled/batch.run_basins``) that runs until it has
clearly settled:

- *at a steady state*: after a piece of ``CHECK_EVERY_S`` every state lies within AT_KPA /
  AT_MM (``circuit_settling``'s "at") of a stable steady state of ``circuit_equilibria``;
- *on a known cycle*: at a section hit (a valve's upward crossing of x_open, or a maximum of
  the first node pressure) the state lies within the same tolerance of a known cycle's hit of
  that section;
- *on a cycle of its own*: three successive hits of one section agree within it, with a
  pressure swing of more than the metrics' oscillation threshold between each.

The known cycles come from a pilot: a coarse sub-grid runs first without cycle targets, and
the cycles it finds on its own become targets for the rest, so most oscillating cells stop at
their first section hit instead of after three. Cycle detections are grouped by section state
and then merged by their invariants (each valve's mode, Delta p range, period: one compiled
run of a few periods from the section state, named by the kernel's ``window_metrics``), so
the same cycle seen on two sections is one attractor. A cell that has not settled after
``duration_s`` is *unsettled* (index -1), one whose run failed is *failed* (-2): neither is
guessed.

What this cannot see: an attractor the grid never reaches is not listed unless it is a stable
steady state; two cycles with the same modes whose periods and Delta p ranges agree to
CYCLE_SAME_REL are one; tolerances are those of AT_KPA / AT_MM, so a basin thinner than the
integration error (rtol) near its boundary is not resolved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import cast

import numpy as np

from analog.analysis.circuit_equilibria import steady_states
from analog.analysis.circuit_settling import AT_KPA, AT_MM
from analog.backends.settings import CompiledSettings
from analog.circuit.circuit import Circuit
from analog.circuit.elements.valve import Valve
from analog.model.air import P_ATM_KPA
from analog.analysis.basin_axes import MAX_CELLS_PER_AXIS, Axis, parse_axis  # noqa: F401  (the map's axes)
from analog.model.params import ParameterError

#: the settling checks for steady states come after every piece of this many seconds
CHECK_EVERY_S = 0.1
#: cells of the pilot sub-grid per axis (its cycles become targets for the rest)
PILOT_PER_AXIS = 12
#: two cycle detections are one cycle when their section states agree within this many times
#: the settling tolerance (each detection is within it of the true cycle; the pair within twice)
SAME_SECTION_FACTOR = 10.0
#: two cycles are one when each valve's mode agrees and period and Delta p range agree to this
#: (relative, with 0.01 kPa absolute on Delta p): the same cycle seen on two sections differs
#: by the integration error only
CYCLE_SAME_REL = 1e-3
#: the describing run of a cycle lasts this many of its periods
DESCRIBE_PERIODS = 4
UNSETTLED = -1
FAILED = -2
STEADY, CYCLE = "steady", "cycle"


@dataclass(frozen=True)
class Attractor:
    """One attractor of a basin map: ``kind`` steady or cycle, each valve's mode, and for a
    steady state its state (``state_names`` order, kPa and mm) and kind (stable node ...), for
    a cycle each valve's Delta p range (kPa) and the period (s); ``cells``: how many cells end
    on it."""

    kind: str
    modes: tuple[str, ...]
    state: tuple[float, ...] | None = None
    steady_kind: str | None = None
    dp_min_kpa: tuple[float, ...] | None = None
    dp_max_kpa: tuple[float, ...] | None = None
    period_s: float | None = None
    cells: int = 0

    def label(self, valve_names) -> str:
        """``oscillation`` / ``regulation`` for one valve; ``v1 oscillation, v2 closed`` for more."""
        if len(self.modes) == 1:
            return self.modes[0]
        return ", ".join(f"{v} {m}" for v, m in zip(valve_names, self.modes))

    def as_dict(self, state_names, valve_names) -> dict:
        """JSON-safe description by state and valve name."""
        d = {
            "kind": self.kind,
            "label": self.label(valve_names),
            "modes": dict(zip(valve_names, self.modes)),
            "cells": self.cells,
        }
        if self.kind == STEADY:
            assert self.state is not None  # a steady attractor has its state
            d.update({"state": dict(zip(state_names, self.state)), "steady_kind": self.steady_kind})
        else:
            assert self.dp_min_kpa is not None and self.dp_max_kpa is not None  # a cycle has its range
            d.update(
                {
                    "dp_min_kpa": dict(zip(valve_names, self.dp_min_kpa)),
                    "dp_max_kpa": dict(zip(valve_names, self.dp_max_kpa)),
                    "period_s": self.period_s,
                }
            )
        return d


@dataclass(frozen=True)
class BasinMap:
    """Per cell (rows: ``y`` values, columns: ``x`` values) the index of the attractor its
    start ends on (-1 unsettled, -2 failed), the attractors, and what the computation cost."""

    x: Axis
    y: Axis
    state_names: tuple[str, ...]
    valve_names: tuple[str, ...]
    t_inputs_s: float
    cells: np.ndarray = field(repr=False)
    attractors: tuple[Attractor, ...]
    duration_s: float
    settings: CompiledSettings
    method: str
    wall_s: float
    steps: int
    settle_time_s: np.ndarray = field(repr=False)
    separatrix: object = None  # the single valve's unstable cycle (analysis.cycles.LimitCycle)
    stable_cycle: object = None  # ... and its stable one, from the same analysis

    def counts(self) -> dict[str, int]:
        """Cells per attractor label, plus ``unsettled`` and ``failed``."""
        out = {f"#{i} {a.label(self.valve_names)}": a.cells for i, a in enumerate(self.attractors)}
        out["unsettled"] = int(np.sum(self.cells == UNSETTLED))
        out["failed"] = int(np.sum(self.cells == FAILED))
        return out

    def settle_summary(self) -> dict:
        """Median and largest simulated time (s) after which a cell settled (None: none did)."""
        t = self.settle_time_s[np.isfinite(self.settle_time_s)]
        return {"median": float(np.median(t)) if t.size else None, "max": float(t.max()) if t.size else None}

    def as_dict(self) -> dict:
        """JSON-safe: axes, cells (rows over y), attractors, counts, cost and the separatrix."""
        d = {
            "x": self.x.as_dict(),
            "y": self.y.as_dict(),
            "state_names": list(self.state_names),
            "valves": list(self.valve_names),
            "t_inputs_s": self.t_inputs_s,
            "cells": self.cells.tolist(),
            "cell_codes": {"-1": "unsettled", "-2": "failed"},
            "attractors": [a.as_dict(self.state_names, self.valve_names) for a in self.attractors],
            "counts": self.counts(),
            "duration_s": self.duration_s,
            "check_every_s": CHECK_EVERY_S,
            "rtol": self.settings.rtol,
            "atol": self.settings.atol,
            "method": self.method,
            "settle_tolerance": {"kpa": AT_KPA, "mm": AT_MM},
            "wall_s": self.wall_s,
            "steps": self.steps,
            "settle_time_s": self.settle_summary(),
        }
        for key in ("separatrix", "stable_cycle"):
            c = getattr(self, key)
            d[key] = None if c is None else {**c.as_dict(), "x_mm": c.x_mm.tolist(), "dp_kpa": c.dp_kpa.tolist()}
        return d


def check_start_domain(circuit: Circuit, name: str, lo: float, hi: float, flag: str, label: str | None = None) -> None:
    """A start range of state ``name`` outside the physical domain is refused: a gauge pressure
    below vacuum (-101.325 kPa) or a dome position outside the valve's travel
    (``ValveParams.travel_mm``, the bound every start of a valve takes); the message names
    ``--flag`` and ``label`` (default the state's name)."""
    label = name if label is None else label
    if name.startswith("p("):
        if lo < -P_ATM_KPA:
            raise ParameterError(f"--{flag}: {label} from {lo:g} kPa lies below vacuum ({-P_ATM_KPA:g} kPa gauge)")
    elif name.startswith("x("):
        a, b = cast(Valve, circuit.element(name[2:-1])).valve.travel_mm  # an x state is a valve's
        slack = 1e-9 * max(1.0, abs(a), abs(b))  # 9.2 + 3.7 is 12.899999999999999 in floats
        if lo < a - slack or hi > b + slack:
            raise ParameterError(
                f"--{flag}: {label} {lo:g}..{hi:g} mm leaves the dome's travel {a:g}..{b:g} mm "
                "(from the rest position -h0 to the spring's bar stretched to twice its length)"
            )


def _codes(ode, Y0: np.ndarray) -> np.ndarray:
    """Branch code per start (bit j: valve j open): above x_open open; exactly on it, open when
    the closed field moves the dome up (as ``CircuitOde.initial_branches``)."""
    sw = np.array(ode.switch_index, int)
    xo = np.array(ode.x_open_mm, float)
    codes = ((Y0[:, sw] > xo) * (1 << np.arange(len(sw)))).sum(axis=1).astype(np.int64)
    for p in np.nonzero((Y0[:, sw] == xo).any(axis=1))[0]:
        branches = ["open" if c else "closed" for c in ((codes[p] >> np.arange(len(sw))) & 1)]
        rhs, _ = ode.functions(branches)
        dy = rhs(0.0, Y0[p])
        for j, k in enumerate(sw):
            if Y0[p, k] == xo[j] and dy[k] > 0:
                codes[p] |= 1 << j
    return codes


def _section_code(ode, y: np.ndarray, section: int) -> int:
    """Branch code at a section hit: valve ``section``'s upward crossing leaves it open."""
    code = 0
    for j, (k, xo) in enumerate(zip(ode.switch_index, ode.x_open_mm)):
        if y[k] > xo or (j == section and y[k] == xo):
            code |= 1 << j
    return code


def _method(prep, duration_s: float, settings: CompiledSettings) -> str:
    """The integrator for every cell: the one given, or for ``auto`` the one that took most of
    the steps of the circuit's own run from its start (``auto`` may switch within a run; the
    pieces of a cell are too short for its probes to pay)."""
    if settings.method != "auto":
        return settings.method
    from analog.backends.compiled.backend import ROSENBROCK, STIFF_SCHEME, interruptible, run_kernel

    counts = interruptible(lambda control: run_kernel(prep, duration_s, settings, control)).stats
    return ROSENBROCK[STIFF_SCHEME] if counts.rosenbrock_steps > counts.dopri5_steps else "dopri5"


def _describe_cycles(prep, ode, circuit, reps, settings: CompiledSettings, method: str) -> list[dict]:
    """Each valve's mode, Delta p range (kPa) and the period (s) of each cycle representative
    (section, state on the section, period), from one compiled run of DESCRIBE_PERIODS periods
    (``run_batch``: the kernel's ``window_metrics`` over the whole run, steady modes named by
    ``steady_mode``)."""
    from analog.backends.compiled.batch import BatchPoints, run_batch
    from analog.model.modes import mode_bounds
    from analog.results.metrics import OSCILLATION_THRESHOLD_KPA, STEADY_MODES, steady_mode

    Y0 = np.array([r[1] for r in reps], float)
    codes = np.array([_section_code(ode, y, s) for s, y, _ in reps], np.int64)
    K = np.tile(prep.k, (len(reps), 1))
    SW = np.tile(prep.sw_xo, (len(reps), 1))
    duration = DESCRIBE_PERIODS * max(r[2] for r in reps)
    out: list[dict[str, list]] = [{"modes": [], "dp_min": [], "dp_max": [], "period": []} for _ in reps]
    s = replace(settings, method=method)
    for name in ode.valve_names:
        valve = circuit.element(name).valve
        pts = BatchPoints(
            K, Y0, codes, SW, np.full(len(reps), valve.x_open_mm), np.full(len(reps), mode_bounds(valve).open_start_mm)
        )
        try:
            rows = run_batch(prep, pts, duration, s, name, OSCILLATION_THRESHOLD_KPA, 0.0, duration)
        except ValueError as exc:  # a valve whose outlet is a pressure-driven node
            raise ParameterError(f"basins: {exc}") from None
        for o, row in zip(out, rows):
            mode = row["mode"]
            if mode in STEADY_MODES:
                mode = steady_mode(valve, row["x_final_mm"])
            o["modes"].append(mode)
            o["dp_min"].append(row["dp_min_kpa"])
            o["dp_max"].append(row["dp_max_kpa"])
            o["period"].append(row["period_s"])
    return out


def _same_cycle(a: dict, b: dict, period_a: float, period_b: float) -> bool:
    if a["modes"] != b["modes"] or not abs(period_a - period_b) <= CYCLE_SAME_REL * max(period_a, period_b):
        return False
    pairs = zip(a["dp_min"] + a["dp_max"], b["dp_min"] + b["dp_max"])
    return all(abs(u - v) <= CYCLE_SAME_REL * max(abs(u), abs(v)) + 0.01 for u, v in pairs)


def _group_sections(sections: np.ndarray, states: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """Group index per detection: same section and states within SAME_SECTION_FACTOR * tol of
    the group's first detection."""
    group = np.full(len(sections), -1)
    g = 0
    while (group < 0).any():
        i = int(np.argmax(group < 0))
        same = (
            (group < 0)
            & (sections == sections[i])
            & np.all(np.abs(states - states[i]) <= SAME_SECTION_FACTOR * tol, axis=1)
        )
        group[same] = g
        g += 1
    return group


def _checked(circuit: Circuit, ode, x: Axis, y: Axis, duration_s: float) -> float:
    """``duration_s`` as a float once the axes, the start domain, the valves and the duration
    are checked (ParameterError naming the flag otherwise)."""
    names = tuple(ode.state_names)
    for ax in (x, y):
        if ax.name not in names:
            raise ParameterError(f"--{ax.flag}: the circuit has no state {ax.name!r}; its states: {', '.join(names)}")
    if x.name == y.name:
        raise ParameterError(f"--x/--y: the same state {x.name!r} twice; give two different states")
    for ax in (x, y):
        check_start_domain(circuit, ax.name, ax.lo, ax.hi, ax.flag)
    if not ode.valve_names:
        raise ParameterError("basins: the circuit has no valve (nothing to name a mode by)")
    duration_s = float(duration_s)
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ParameterError(f"duration: must be > 0, got {duration_s!r}")
    return duration_s


def _merge_cycles(described: list[dict], reps: list) -> tuple[list[int], list[tuple[dict, float]]]:
    """The representatives' cycles merged by their invariants into cycle attractors: for each
    representative the index of its attractor, and each attractor's description and period, s."""
    cyc_of_rep: list[int] = []
    cycles: list[tuple[dict, float]] = []
    for d, (_, _, per) in zip(described, reps):
        p_d = d["period"][0] if d["period"] and np.isfinite(d["period"][0]) else per
        hit = next((c for c, (e, p_e) in enumerate(cycles) if _same_cycle(d, e, p_d, p_e)), None)
        if hit is None:
            cycles.append((d, p_d))
            hit = len(cycles) - 1
        cyc_of_rep.append(hit)
    return cyc_of_rep, cycles


def _new_cycles(section: np.ndarray, y_section: np.ndarray, period_s: np.ndarray, tol: np.ndarray):
    """The cycles that cells found on their own, grouped by their section state (``tol``, per
    state): each cell's group, and per group its first cell's (section, section state, period s)."""
    groups = _group_sections(section, y_section, tol) if len(section) else np.zeros(0, int)
    firsts = [np.flatnonzero(groups == g)[0] for g in range(int(groups.max()) + 1 if len(groups) else 0)]
    return groups, [(int(section[i]), y_section[i], float(period_s[i])) for i in firsts]


def _pilot_cells(x: Axis, y: Axis, pilot: bool) -> np.ndarray:
    """The cells of the pilot run (rows: y, columns: x): a coarse sub-grid of at most
    ``PILOT_PER_AXIS`` cells an axis; every cell when ``pilot`` is False (no pilot)."""
    sub = np.full((y.n, x.n), not pilot)
    sub[
        np.unique(np.linspace(0, y.n - 1, min(PILOT_PER_AXIS, y.n)).round().astype(int))[:, None],
        np.unique(np.linspace(0, x.n - 1, min(PILOT_PER_AXIS, x.n)).round().astype(int))[None, :],
    ] = True
    return sub


def _in_grid_order(n_pts: int, n_states: int, *runs) -> tuple:
    """The outcomes of the runs (``(cell indices, run_basins result)`` pairs) in grid order:
    status, kind, index, section, period (s), settling time (s), section state, and the steps."""
    status, kind, index, section = (np.zeros(n_pts, int) for _ in range(4))
    period, t_set = np.full(n_pts, np.nan), np.full(n_pts, np.nan)
    y_sec = np.full((n_pts, n_states), np.nan)
    steps = 0
    for idx, r in runs:
        status[idx], kind[idx], index[idx], section[idx] = r.status, r.kind, r.index, r.section
        period[idx], t_set[idx], y_sec[idx] = r.period_s, r.t_s, r.y_section
        steps += int(r.steps.sum())
    return status, kind, index, section, period, t_set, y_sec, steps


def _attractors(stable: list, cycles: list[tuple[dict, float]], cells: np.ndarray) -> list[Attractor]:
    """The map's attractors: the stable steady states, then the cycles, each with its count of
    cells (``cells``: each cell's attractor index)."""
    atts = [Attractor(STEADY, s.modes, tuple(s.y), s.kind, cells=int(np.sum(cells == i))) for i, s in enumerate(stable)]
    for c, (d, p_d) in enumerate(cycles):
        # a valve's Delta p swings through the period; the period is the first oscillating valve's
        osc = [p for p, m in zip(d["period"], d["modes"]) if m == "oscillation" and np.isfinite(p)]
        atts.append(
            Attractor(
                CYCLE,
                tuple(d["modes"]),
                dp_min_kpa=tuple(d["dp_min"]),
                dp_max_kpa=tuple(d["dp_max"]),
                period_s=float(osc[0] if osc else p_d),
                cells=int(np.sum(cells == len(stable) + c)),
            )
        )
    return atts


def _cell_starts(ode, prep, x: Axis, y: Axis) -> tuple:
    """(the grid's shape, rows: y, columns: x; and per cell, in row order: the start Y0, its
    branch code, the constants K and the valves' x_open SW): every state at the circuit's start
    but ``x.name`` and ``y.name``."""
    names = tuple(ode.state_names)
    gx, gy = np.meshgrid(x.values, y.values)
    Y0 = np.tile(ode.y0.astype(float), (gx.size, 1))
    Y0[:, names.index(x.name)], Y0[:, names.index(y.name)] = gx.ravel(), gy.ravel()
    return gx.shape, Y0, _codes(ode, Y0), np.tile(prep.k, (len(Y0), 1)), np.tile(prep.sw_xo, (len(Y0), 1))


def basins(
    circuit: Circuit,
    x: Axis,
    y: Axis,
    duration_s: float,
    t_inputs_s: float = 0.0,
    settings: CompiledSettings = CompiledSettings(rtol=1e-6, atol=1e-8),
    pilot: bool = True,
    progress=None,
) -> BasinMap:
    """The basin map of ``circuit`` over the states ``x.name`` and ``y.name`` (kPa, mm), every
    other state at the circuit's start, the inputs frozen at ``t_inputs_s`` (s), each cell run
    for at most ``duration_s`` (s) with ``settings`` (see the module docstring for the method
    and its limits; ``pilot=False`` skips the pilot, so every cell must find its cycle on its
    own: for measuring what the pilot saves; ``progress``: called with the fraction of the cells
    run, 0 to 1, a few times a second while they run). ParameterError for a state the circuit
    lacks, the same state twice, or a start outside the physical domain (``check_start_domain``)."""
    import time

    from analog.backends.compiled.backend import prepare
    from analog.backends.compiled.batch import frozen_inputs, run_basins
    from analog.backends.ode.assemble import assemble
    from analog.results.metrics import OSCILLATION_THRESHOLD_KPA

    t_wall = time.perf_counter()
    ode = assemble(circuit)
    names = tuple(ode.state_names)
    duration_s = _checked(circuit, ode, x, y, duration_s)
    prep = frozen_inputs(prepare(circuit), t_inputs_s)
    method = _method(prep, duration_s, settings)

    states, _ = steady_states(ode, t_inputs_s, [ode.y0.copy()])
    stable = [s for s in states if s.stable]
    tol = np.array([AT_KPA if n.startswith("p(") else AT_MM for n in names])

    shape, Y0, codes, K, SW = _cell_starts(ode, prep, x, y)
    steady = np.array([s.y for s in stable], float).reshape(-1, len(names))

    def run(idx, cyc_sec, cyc_y, before=0):
        # ``before``: the cells run already (the pilot's), so the fraction goes once from 0 to 1
        tick = None if progress is None else (lambda done: progress((before + done) / len(Y0)))
        return run_basins(
            prep,
            Y0[idx],
            codes[idx],
            K[idx],
            SW[idx],
            CHECK_EVERY_S,
            duration_s,
            settings,
            method,
            steady,
            cyc_sec,
            cyc_y,
            tol,
            OSCILLATION_THRESHOLD_KPA,
            tick,
        )

    # the pilot: a coarse sub-grid without cycle targets
    sub = _pilot_cells(x, y, pilot)
    pilot_idx = np.nonzero(sub.ravel())[0]
    rest = np.nonzero(~sub.ravel())[0]
    from analog.backends.compiled import kernel as kn
    from analog.backends.compiled.records import KernelStatus

    ok = KernelStatus.OK
    r0 = run(pilot_idx, np.zeros(0), np.zeros((0, len(names))))
    new0 = np.nonzero((r0.status == ok) & (r0.kind == kn.SETTLE_NEW_CYCLE))[0]
    g0, targets = _new_cycles(r0.section[new0], r0.y_section[new0], r0.period_s[new0], tol)
    t_sec = np.array([t[0] for t in targets], np.int64)
    t_y = np.array([t[1] for t in targets], float).reshape(-1, len(names))
    r1 = run(rest, t_sec, t_y, len(pilot_idx))

    # every point's outcome in grid order
    n_pts = len(Y0)
    status, kind, index, section, period, t_set, y_sec, steps = _in_grid_order(
        n_pts, len(names), (pilot_idx, r0), (rest, r1)
    )

    # cycles: the targets, then the main run's own detections grouped by section state
    new1 = np.nonzero((status == ok) & (kind == kn.SETTLE_NEW_CYCLE) & ~sub.ravel())[0]
    g1, found = _new_cycles(section[new1], y_sec[new1], period[new1], tol)
    reps = targets + found
    rep_of = np.full(n_pts, -1)
    rep_of[pilot_idx[new0]] = g0
    rep_of[new1] = len(targets) + g1
    on_target = (status == ok) & (kind == kn.SETTLE_CYCLE)
    rep_of[on_target] = index[on_target]

    described = _describe_cycles(prep, ode, circuit, reps, settings, method) if reps else []
    cyc_of_rep, cycles = _merge_cycles(described, reps)

    cells = np.full(n_pts, UNSETTLED)
    at_steady = (status == ok) & (kind == kn.SETTLE_STEADY)
    cells[at_steady] = index[at_steady]
    cyc_pts = rep_of >= 0
    cells[cyc_pts] = len(stable) + np.array(cyc_of_rep, int)[rep_of[cyc_pts]]
    cells[status != ok] = FAILED
    atts = _attractors(stable, cycles, cells)
    settled = np.where(cells >= 0, t_set, np.nan)
    return BasinMap(
        x,
        y,
        names,
        tuple(ode.valve_names),
        float(t_inputs_s),
        cells.reshape(shape),
        tuple(atts),
        duration_s,
        settings,
        method,
        time.perf_counter() - t_wall,
        steps,
        settled.reshape(shape),
    )


#: the single valve's start variables, by the names of its start flags
SINGLE_VALVE_VARS = {"dp0": "p(chamber)", "x0": "x(valve)"}


def single_valve_basins(
    system,
    x: Axis,
    y: Axis,
    duration_s: float = 20.0,
    settings: CompiledSettings = CompiledSettings(rtol=1e-6, atol=1e-8),
    separatrix: bool = True,
    pilot: bool = True,
    progress=None,
) -> BasinMap:
    """The basin map of the paper's single valve over its start (``dp0`` kPa, ``x0`` mm: the
    names of its start flags), with the principal cycles of ``analysis.cycles`` (the unstable
    one is the separatrix between regulation and oscillation) when ``separatrix``; ``pilot``
    and ``progress`` as in ``basins``."""
    from analog.circuit.single_valve import single_valve_circuit
    from analog.model.params import InitialState

    for ax in (x, y):
        if ax.name not in SINGLE_VALVE_VARS:
            raise ParameterError(
                f"--{ax.flag}: the single valve's start variables are dp0 (kPa) and x0 (mm), got {ax.name!r}"
            )
    circuit = single_valve_circuit(system, InitialState.closed(system.valve))
    for ax in (x, y):  # named as the user wrote them
        check_start_domain(circuit, SINGLE_VALVE_VARS[ax.name], ax.lo, ax.hi, ax.flag, ax.name)
    res = basins(
        circuit,
        replace(x, name=SINGLE_VALVE_VARS[x.name]),
        replace(y, name=SINGLE_VALVE_VARS[y.name]),
        duration_s,
        0.0,
        settings,
        pilot,
        progress,
    )
    res = replace(res, x=x, y=y)
    if separatrix:
        from analog.analysis.cycles import principal_cycles

        try:
            cycles = principal_cycles(system)
        except ParameterError:
            cycles = []
        unstable = [c for c in cycles if not c.stable]
        stable_c = [c for c in cycles if c.stable]
        res = replace(
            res, separatrix=unstable[0] if unstable else None, stable_cycle=stable_c[-1] if stable_c else None
        )
    return res

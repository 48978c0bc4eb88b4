"""Branch-wise integration of Eqs. 14-15 between lines of the phase plane, forward or backward.

The limit-cycle search needs trajectories that stop where they cross a line of the (x, dp)
plane, in a given order, and that may run backward in time (an unstable cycle attracts the
backward flow). As in the transients (``backends/ode/integrate``), each side of x_open is
integrated with its own smooth right-hand side (``model.numeric.branch_rhs``) and the x_open
crossing is a terminal event where the integration restarts on the other branch, so the jumps
of the modified model (Eq. 36) and of the rho conductance (Eq. 37) are crossed exactly. A
crossing that enters and leaves inside one step (grazing, the orbits next to a fold of limit
cycles) is found on the steps' dense output and handled as the same event
(``backends/ode/grazing``).

Why its own loop and not the transients' one: it runs backward in time, stops on lines of the
phase plane in a given order and slides along x_open (Filippov) where backward trajectories
meet the repelling band; a transient needs none of that, and the analysis needs none of a
circuit's inputs, breakpoints or traces.

Backward time is the forward flow of the negated field, so every event keeps its forward-time
meaning of "direction": the sign change of g seen along the integration.

Sliding. Where p_S jumps at x_open (modified model), the points of x_open with
p_S(x_open+) < dp < p_S(x_open-) repel the flow on both sides: forward trajectories only leave
them. In backward time the same band attracts from both sides, and a trajectory that reaches it
slides along x_open (Filippov's convex combination of the two fields with dx/dt = 0) until dp
reaches an edge of the band, where it leaves into the side whose dome velocity vanishes there.
The unstable limit cycles of the modified model contain such a segment (see ``cycles``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from analog.backends.ode.grazing import grazing_time, may_graze
from analog.model import physics as ph
from analog.model.numeric import branch_rhs
from analog.model.numeric import ValveFunctions
from analog.model.params import ParameterError, ValveSystem, check_number

#: Consecutive zero-length segments at x_open after which a run is declared chattering (a
#: safeguard: true sliding is detected at the crossing and integrated along x_open).
MAX_ZENO = 20


@dataclass(frozen=True)
class FlowSettings:
    """Integrator settings of the analysis (tighter than a transient: a cycle is a fixed point
    of a return map, found by root finding on integrated values).

    ``method``/``rtol``/``atol`` go to ``solve_ivp`` (atol in kPa and mm); ``t_max_s`` caps
    one integration (s of model time).
    """

    method: str = "LSODA"
    rtol: float = 1e-9
    atol: float = 1e-9
    t_max_s: float = 200.0

    def __post_init__(self) -> None:
        for name in ("rtol", "atol", "t_max_s"):
            object.__setattr__(self, name, check_number(name, getattr(self, name), positive=True))
        if self.method not in ("LSODA", "Radau", "BDF", "DOP853", "RK45"):
            raise ParameterError(f"method: expected a solve_ivp method, got {self.method!r}")


@dataclass(frozen=True)
class Line:
    """A crossing condition: ``coord`` ("dp" or "x") passes ``level`` (kPa or mm) with the sign
    ``direction`` (+1 increasing, -1 decreasing) along the integration."""

    coord: str
    level: float
    direction: int

    def value(self, y) -> float:
        """Signed distance of state y = (dp, x) from the line (kPa or mm)."""
        return (y[0] if self.coord == "dp" else y[1]) - self.level


@dataclass(frozen=True)
class Path:
    """An integrated trajectory: t (s, running from 0 in the integration's direction), dp (kPa),
    x (mm); ``reached`` is how many of the requested lines were crossed in order, ``stopped``
    names why it ended ("lines", "target", "escaped", "t_max", "chatter", "failed")."""

    t_s: np.ndarray
    dp_kpa: np.ndarray
    x_mm: np.ndarray
    reached: int
    stopped: str

    @property
    def end(self) -> tuple[float, float]:
        """Last state (dp kPa, x mm)."""
        return float(self.dp_kpa[-1]), float(self.x_mm[-1])


def _field(system: ValveSystem, branch: str, sign: float):
    rhs, jac = branch_rhs(system, branch)
    if sign > 0:
        return rhs, jac

    def rhs_b(t, y):
        a, b = rhs(t, y)
        return [-a, -b]

    def jac_b(t, y):
        (a, b), (c, d) = jac(t, y)
        return [[-a, -b], [-c, -d]]

    return rhs_b, jac_b


def _sliding(system: ValveSystem, sign: float):
    """The dome velocity (forward time, mm/s) of each branch at x_open and the Filippov sliding
    field along x_open (integration time, kPa/s), for states dp (kPa) on x = x_open."""
    fns = ValveFunctions(system.valve)
    a, x_open = fns.args, system.valve.x_open_mm
    q_in, c0 = system.q_in_slpm, system.c0
    vel = {b: fns.scalar(b)["dome_velocity"] for b in ph.BRANCHES}
    flow = {b: fns.scalar(b)["flow"] for b in ph.BRANCHES}

    def velocity(branch: str, dp: float) -> float:
        return vel[branch](dp, x_open, *a)

    def rhs(t, y):
        dp = y[0]
        v_c, v_o = velocity(ph.CLOSED, dp), velocity(ph.OPEN, dp)
        alpha = v_o / (v_o - v_c)  # weight of the closed field that makes dx/dt = 0
        ddp = alpha * (q_in - flow[ph.CLOSED](dp, x_open, *a)) + (1 - alpha) * (q_in - flow[ph.OPEN](dp, x_open, *a))
        return [sign * ddp / c0]

    return velocity, rhs


def _first_graze(sol, rhs, x_open: float, direction: float) -> float | None:
    """The first x_open crossing of ``direction`` (integration time) inside one of the steps of
    ``sol`` (a ``solve_ivp`` result with dense output) whose end points both lie on the side
    before it, or None (``backends/ode/grazing``)."""
    g = sol.y[1] - x_open
    candidates = np.flatnonzero((direction * g[:-1] < 0.0) & (direction * g[1:] < 0.0))
    slopes = {}
    for i in candidates:
        for j in (i, i + 1):
            if j not in slopes:
                slopes[j] = float(rhs(sol.t[j], sol.y[:, j])[1])
        if may_graze(g[i], g[i + 1], slopes[i], slopes[i + 1], sol.t[i + 1] - sol.t[i], direction):
            step = sol.sol.interpolants[i]  # the step's own polynomial, also at its start
            t_graze = grazing_time(step, sol.t[i], sol.t[i + 1], 1, x_open, direction)
            if t_graze is not None:
                return t_graze
    return None


class _Walk:
    """The state of one ``integrate`` call between its legs: time, state, the valve's branch,
    the line to cross next, whether it slides along x_open, the count of instant re-crossings
    and the pieces of the path so far."""

    def __init__(self, y: np.ndarray, branch: str):
        self.t, self.y, self.branch = 0.0, y, branch
        self.stage, self.zeno, self.sliding = 0, 0, False
        self.ts, self.dps, self.xs = [np.array([0.0])], [np.array([y[0]])], [np.array([y[1]])]

    def add(self, t, dp, x) -> None:
        self.ts.append(t)
        self.dps.append(dp)
        self.xs.append(x)


def _stop_events(targets, box) -> list:
    """solve_ivp events that end a leg: each target's circle (dp kPa, x mm, radius) and the
    box's walls (dp_lo, dp_hi kPa, x_lo, x_hi mm)."""
    events: list[Callable[..., float]] = []
    for tdp, tx, r in targets:

        def near(t, yy, tdp=tdp, tx=tx, r=r):
            return (yy[0] - tdp) ** 2 + (yy[1] - tx) ** 2 - r * r

        near.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
        near.direction = -1.0  # type: ignore[attr-defined]  # solve_ivp reads event attributes
        events.append(near)
    if box is not None:
        dp_lo, dp_hi, x_lo, x_hi = box

        def escape(t, yy):
            return min(yy[0] - dp_lo, dp_hi - yy[0], yy[1] - x_lo, x_hi - yy[1])

        escape.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
        escape.direction = -1.0  # type: ignore[attr-defined]  # solve_ivp reads event attributes
        events.append(escape)
    return events


def _slide_leg(
    w: _Walk, line: Line, x_open: float, velocity, slide_rhs, settings: FlowSettings, nudge: float
) -> str | None:
    """One leg along the band of x_open: until the dome leaves it (to the side whose field
    points away) or ``line`` is crossed. Returns why the walk stops, or None to go on."""

    def exit_open(t, yy):
        return velocity(ph.OPEN, yy[0])

    exit_open.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes

    def exit_closed(t, yy):
        return velocity(ph.CLOSED, yy[0])

    exit_closed.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes

    def on_level(t, yy):
        return yy[0] - line.level if line.coord == "dp" else 1.0

    on_level.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
    on_level.direction = float(line.direction)  # type: ignore[attr-defined]  # solve_ivp reads event attributes
    sol = solve_ivp(
        slide_rhs,
        (w.t, settings.t_max_s),
        [w.y[0]],
        method="LSODA",
        rtol=settings.rtol,
        atol=settings.atol,
        events=[exit_open, exit_closed, on_level],
    )
    w.add(sol.t[1:], sol.y[0, 1:], np.full(len(sol.t) - 1, x_open))
    if sol.status == -1:
        return "failed"
    w.t, w.y = float(sol.t[-1]), np.array([sol.y[0, -1], x_open])
    if sol.status != 1:
        return "t_max"
    if len(sol.t_events[2]):
        w.stage += 1
        return None
    w.sliding = False
    w.branch = ph.OPEN if len(sol.t_events[0]) else ph.CLOSED
    w.y[1] = x_open + (nudge if w.branch == ph.OPEN else -nudge)
    return None


def _smooth_leg(
    w: _Walk,
    line: Line,
    x_open: float,
    sign: float,
    fields_,
    velocity,
    stop_events: list,
    n_targets: int,
    settings: FlowSettings,
) -> str | None:
    """One leg on the valve's current branch: until x_open is crossed (or grazed inside a step),
    ``line`` is crossed, or a stop event fires. Returns why the walk stops, or None to go on."""
    rhs, jac = fields_[w.branch]

    def crossing(t, yy):
        return yy[1] - x_open

    crossing.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
    crossing.direction = 1.0 if w.branch == ph.CLOSED else -1.0  # type: ignore[attr-defined]  # solve_ivp reads event attributes

    def on_line(t, yy):
        return line.value(yy)

    on_line.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
    on_line.direction = float(line.direction)  # type: ignore[attr-defined]  # solve_ivp reads event attributes
    kwargs = {"jac": jac} if settings.method in ("LSODA", "Radau", "BDF") else {}
    try:
        sol = solve_ivp(
            rhs,
            (w.t, settings.t_max_s),
            w.y,
            method=settings.method,
            rtol=settings.rtol,
            atol=settings.atol,
            events=[crossing, on_line, *stop_events],
            dense_output=True,
            **kwargs,
        )
    except ValueError:
        # solve_ivp's event root finder rejects a bracket when the dense output disagrees
        # with the step's end points in sign (a grazing touch of a line within round-off).
        return "failed"
    if sol.status == -1:
        w.add(sol.t[1:], sol.y[0, 1:], sol.y[1, 1:])
        return "failed"
    # solve_ivp tests x_open at step ends only; a crossing in and out inside one step comes
    # before anything it stopped at
    t_graze = _first_graze(sol, rhs, x_open, crossing.direction)  # type: ignore[attr-defined]  # set above
    t0 = w.t
    if t_graze is not None:
        keep = sol.t < t_graze
        y_graze = sol.sol(t_graze)
        w.add(
            np.append(sol.t[keep][1:], t_graze),
            np.append(sol.y[0, keep][1:], y_graze[0]),
            np.append(sol.y[1, keep][1:], x_open),
        )
        w.t, w.y = float(t_graze), np.array(y_graze, float)
    else:
        w.add(sol.t[1:], sol.y[0, 1:], sol.y[1, 1:])
        w.t, w.y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status != 1:
            return "t_max"
    if t_graze is not None or len(sol.t_events[0]):
        w.y[1] = x_open
        other = ph.OPEN if w.branch == ph.CLOSED else ph.CLOSED
        v_other = sign * velocity(other, w.y[0])
        if (other == ph.OPEN and v_other <= 0) or (other == ph.CLOSED and v_other >= 0):
            w.sliding = True  # the other side pushes straight back: the band of x_open
            return None
        w.branch = other
        w.zeno = w.zeno + 1 if w.t - t0 < 1e-12 * max(1.0, w.t) else 0
        return "chatter" if w.zeno > MAX_ZENO else None
    if len(sol.t_events[1]):
        w.stage += 1
        w.zeno = 0
        return None
    return "target" if n_targets > 0 and any(len(e) for e in sol.t_events[2 : 2 + n_targets]) else "escaped"


def integrate(
    system: ValveSystem,
    dp0_kpa: float,
    x0_mm: float,
    lines: list[Line],
    backward: bool = False,
    targets: Sequence[tuple[float, float, float]] = (),
    settings: FlowSettings = FlowSettings(),
    box: tuple[float, float, float, float] | None = None,
) -> Path:
    """Integrate from (dp0, x0) until ``lines`` have been crossed one after the other, a
    ``target`` (dp kPa, x mm, radius in scaled units) is reached, the state leaves ``box``
    (dp_lo, dp_hi kPa, x_lo, x_hi mm; backward orbits outside a stable cycle run off to
    infinity), or ``t_max_s`` has passed.

    The target radius is measured in units of 1 kPa for dp and 1 mm for x; targets are the
    attracting equilibria, where a trajectory never returns to a section. A trajectory that
    reaches the repelling band of x_open in backward time slides along it (module docstring).
    """
    x_open = system.valve.x_open_mm
    sign = -1.0 if backward else 1.0
    fields_ = {b: _field(system, b, sign) for b in ph.BRANCHES}
    velocity, slide_rhs = _sliding(system, sign)
    w = _Walk(np.array([dp0_kpa, x0_mm], float), ph.OPEN if x0_mm > x_open else ph.CLOSED)
    # Leaving the band tangentially, the trajectory starts on x_open with zero dome velocity;
    # this nudge (mm) puts it on its new side so the x_open event does not fire at once.
    nudge = 1e-9 * max(1.0, abs(x_open))
    stop_events = _stop_events(targets, box)
    stopped = "t_max"
    while w.t < settings.t_max_s and w.stage < len(lines):
        line = lines[w.stage]
        if w.sliding:
            why = _slide_leg(w, line, x_open, velocity, slide_rhs, settings, nudge)
        else:
            why = _smooth_leg(w, line, x_open, sign, fields_, velocity, stop_events, len(targets), settings)
        if why is not None:
            stopped = why
            break
    else:
        if w.stage >= len(lines):
            stopped = "lines"
    return Path(np.concatenate(w.ts), np.concatenate(w.dps), np.concatenate(w.xs), w.stage, stopped)

"""scipy reference back end: Eqs. 14-15 integrated with ``solve_ivp``, one branch at a time.

The spring law (modified model, Eq. 36) and the conductance (rho > 0, Eq. 37) jump at
x = x_open. Instead of letting step-size control stumble over the jump, each branch is
integrated with its own smooth right-hand side and the crossing is located as a terminal
event; the integration restarts there on the other branch. So the jumps are crossed exactly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from . import physics as ph
from .numeric import ValveFunctions
from .params import InitialState, ValveSystem
from .result import FAILED, OK, Result, failed
from .settings import ScipySettings

#: Consecutive zero-length segments after which the run is declared chattering at x_open.
MAX_ZENO = 50
_USES_JACOBIAN = ("Radau", "BDF", "LSODA")


def branch_rhs(system: ValveSystem, branch: str):
    """Right-hand side f(t, [dp, x]) -> [ddp/dt (kPa/s), dx/dt (mm/s)] of one branch, and its
    analytic Jacobian, both rendered from ``physics``."""
    fns = ValveFunctions(system.valve)
    f = fns.scalar(branch)
    args = fns.args
    flow, flow_ddp, flow_dx = f["flow"], f["flow_ddp"], f["flow_dx"]
    vel, vel_ddp, vel_dx = f["dome_velocity"], f["dome_velocity_ddp"], f["dome_velocity_dx"]
    q_in, c0 = system.q_in_slpm, system.c0

    # A trial stage of an explicit method can overshoot x far past x_open on a stiff dome
    # (small b); exp(psi (x_open - x)) then overflows, which ``math`` raises. NaN instead makes
    # the step control reject the trial step and shrink it, as it would any bad step.
    nan2 = [float("nan"), float("nan")]

    def rhs(t, y):
        dp, x = float(y[0]), float(y[1])   # Python floats: overflow raises instead of warning
        try:
            return [(q_in - flow(dp, x, *args)) / c0, vel(dp, x, *args)]
        except OverflowError:
            return nan2

    def jac(t, y):
        dp, x = float(y[0]), float(y[1])
        try:
            return [[-flow_ddp(dp, x, *args) / c0, -flow_dx(dp, x, *args) / c0],
                    [vel_ddp(dp, x, *args), vel_dx(dp, x, *args)]]
        except OverflowError:
            return [nan2, nan2]

    return rhs, jac


def _branch_of(system: ValveSystem, x_mm: float, dp_kpa: float | None = None) -> str:
    """Branch of a state. x = x_open itself is on the closed side (physics: closed for
    x <= x_open, as ngspice's ternary has it); when the closed-branch velocity there is
    positive the dome leaves at once into x > x_open, so the run starts on the open branch
    (starting the closed branch while the dome rises makes the crossing event fire at t0
    itself, which solve_ivp cannot bracket)."""
    x_open = system.valve.x_open_mm
    if x_mm == x_open and dp_kpa is not None:
        fns = ValveFunctions(system.valve)
        if fns.scalar(ph.CLOSED)["dome_velocity"](dp_kpa, x_mm, *fns.args) > 0:
            return ph.OPEN
    return ph.OPEN if x_mm > x_open else ph.CLOSED


@dataclass
class BranchwiseRun:
    """Raw output of ``integrate_branchwise``: every accepted point (t in s, y = [dp kPa, x mm]),
    the dense interpolant and start time of each segment (when asked for), solver counts, and
    status/message."""

    t: np.ndarray
    y: np.ndarray
    segments: list
    bounds: np.ndarray
    counts: dict
    status: str = OK
    message: str = ""


def integrate_branchwise(system: ValveSystem, start: InitialState, duration_s: float,
                         settings: ScipySettings, dense_output: bool = False) -> BranchwiseRun:
    """Eqs. 14-15 with one smooth right-hand side per branch, the x_open crossing located as a
    terminal event and the integration restarted there on the other branch (so the jumps of
    Eqs. 36-37 are crossed exactly). Shared by the back end and the study's reference."""
    x_open = system.valve.x_open_mm
    rhs_jac = {b: branch_rhs(system, b) for b in ph.BRANCHES}

    def crossing(t, y):
        return y[1] - x_open

    crossing.terminal = True
    ts, ys = [np.array([0.0])], [np.array([[start.dp_kpa], [start.x_mm]])]
    segments, bounds = [], []
    t, y = 0.0, np.array([start.dp_kpa, start.x_mm])
    branch = _branch_of(system, start.x_mm, start.dp_kpa)
    counts = {"nfev": 0, "njev": 0, "nlu": 0, "events": 0, "segments": 0}
    zeno = 0
    status, message = OK, ""
    while t < duration_s:
        rhs, jac = rhs_jac[branch]
        crossing.direction = 1.0 if branch == ph.CLOSED else -1.0
        kwargs = {"jac": jac} if settings.use_jacobian and settings.method in _USES_JACOBIAN else {}
        try:
            sol = solve_ivp(rhs, (t, duration_s), y, method=settings.method, rtol=settings.rtol,
                            atol=settings.atol, events=crossing, dense_output=dense_output,
                            max_step=settings.max_step_s or np.inf, **kwargs)
        except ValueError as exc:  # the x_open event could not be bracketed (grazing crossing)
            status = FAILED
            message = (f"solve_ivp ({settings.method}) could not locate the x_open crossing near "
                       f"t = {t:.6g} s ({exc}); tighten rtol or perturb the start off x_open")
            break
        counts["segments"] += 1
        for key in ("nfev", "njev", "nlu"):
            counts[key] += int(getattr(sol, key, 0))
        ts.append(sol.t[1:]); ys.append(sol.y[:, 1:])
        if dense_output and sol.sol is not None:
            segments.append(sol.sol)
            bounds.append(t)
        if sol.status == -1:
            status, message = FAILED, f"solve_ivp ({settings.method}) failed at t = {sol.t[-1]:.6g} s: {sol.message}"
            break
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:  # crossed x_open: restart exactly on the boundary, other branch
            counts["events"] += 1
            y[1] = x_open
            branch = ph.OPEN if branch == ph.CLOSED else ph.CLOSED
            zeno = zeno + 1 if len(sol.t) <= 2 and sol.t[-1] - sol.t[0] < 1e-12 * max(1.0, t) else 0
            if zeno > MAX_ZENO:
                status = FAILED
                message = (f"the dome chatters at x_open = {x_open} mm near t = {t:.6g} s "
                           f"({MAX_ZENO} zero-length segments); perturb the start or change damping")
                break
    return BranchwiseRun(np.concatenate(ts), np.concatenate(ys, axis=1), segments, np.array(bounds),
                         counts, status, message)


def simulate_scipy(system: ValveSystem, start: InitialState, duration_s: float,
                   settings: ScipySettings = ScipySettings()) -> Result:
    """Integrate the single-valve circuit from ``start`` for ``duration_s`` seconds."""
    t_wall = time.perf_counter()
    run = integrate_branchwise(system, start, duration_s, settings)
    t_all, y_all, counts = run.t, run.y, run.counts
    fns = ValveFunctions(system.valve)
    q_out = fns.flow_slpm(y_all[0], y_all[1])
    counts["steps"] = len(t_all) - 1
    wall = time.perf_counter() - t_wall
    if not np.all(np.isfinite(y_all)):
        return failed("scipy", "non-finite state in the scipy solution", wall, **counts)
    return Result("scipy", t_all, y_all[0], y_all[1], q_out, wall, run.status, run.message, counts)

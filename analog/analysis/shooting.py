"""Periodic orbits of any circuit by shooting on the compiled kernel.

A periodic orbit of period T through y0 solves y(T; y0) - y0 = 0, n equations in the n + 1
unknowns (y0, T); a phase condition closes the system. Here it is a Poincare section: one
valve's dome position equals ``level_mm`` (``Section``), a level between the valve's x_open and
the top of its open excursion, crossed upward on the open branch in every opening.

Why not the section at x_open itself: there the valve's laws switch, so the field f jumps
(the conductance jumps from 0; in the modified model the spring pressure jumps too) and the
residual's derivative in T, f(y(T)), is one-sided exactly at the solution. Half-way up the
open excursion the field is smooth, the crossing is fast (the dome snaps open) and so
transversal; the x_open switchings inside the period are crossed transversally too, and the
kernel locates them to 1e-15 of a step, so the flow map y(T; y0) is smooth in (y0, T) there.
The cycle's timing (``cycle_timing``) is still given from the valve's opening at x_open.

The monodromy matrix M = dy(T)/dy0 is taken by finite differences of the flow map at tight
kernel tolerances (``SHOOTING_SETTINGS``): the saltation at each switching is then in M without
being written out. Central differences at two steps estimate their own error
(``Monodromy.error``). Newton on G(y0, T) = [y(T) - y0; y0[i] - level] uses the Jacobian
[[M - I, f(y(T))], [e_i, 0]] from forward differences.

Single shooting, not multiple: the circuits' cycles attract strongly (the closed phase
contracts by |lambda| ~ 450/s), so M - I is close to -I on the contracting directions and the
bordered Jacobian is well conditioned (``docs/cycles-of-circuits.md`` gives the measured
condition numbers); multiple shooting pays off for strongly *expanding* directions, which the
cycles found from transients do not have.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from analog.backends.settings import CompiledSettings
from analog.circuit.circuit import Circuit
from analog.model.params import ParameterError


#: kernel settings of the shooting runs: tight, so that finite differences of the flow map
#: (steps ~1e-5 of the state's scale) see the map and not the integrator's error; dopri5,
#: since at this tolerance the step is held by accuracy, not by the closed phase's stiffness
SHOOTING_SETTINGS = CompiledSettings(rtol=1e-11, atol=1e-13, method="dopri5")
#: relative step of the central differences of the monodromy matrix (and twice it for the
#: error estimate): measured on the sequencer and the single valve, the multipliers agree to
#: 1e-7 or better between this step and twice it (``docs/cycles-of-circuits.md``)
FD_REL_STEP = 1e-5
#: the steps ``floquet`` tries in turn until the error estimate is below FD_GOOD: a circuit
#: whose field is only piecewise smooth in a pressure (the actuator's pchip pressure-volume
#: table) has a flow map that is rough on the scale of 1e-5 (error 1e-2 measured there), and
#: smooth enough on 1e-3 (error 7e-5)
FD_STEPS = (FD_REL_STEP, 1e-4, 1e-3)
FD_GOOD = 1e-6


class ShootingError(RuntimeError):
    """A kernel run of the shooting did not reach its end (status and message inside)."""


@dataclass(frozen=True)
class Section:
    """The Poincare section: valve ``valve``'s dome (state ``index``) at ``level_mm`` mm, crossed
    upward on its open branch; ``x_open_mm`` is that valve's switching position."""

    valve: str
    index: int
    level_mm: float
    x_open_mm: float


class ShootingProblem:
    """A circuit ready for shooting: the compiled kernel's arrays with the inputs frozen at
    ``t_inputs_s`` (a periodic orbit needs an autonomous circuit), and the flow map, field,
    residual and Jacobian at fixed constants (``k``: the kernel's constants array; None: the
    circuit's own)."""

    def __init__(self, circuit: Circuit, t_inputs_s: float = 0.0, settings: CompiledSettings = SHOOTING_SETTINGS):
        from analog.backends.compiled.backend import prepare

        if not circuit.valves:
            raise ParameterError("cycle: the circuit has no valve (a periodic orbit here is a valve's oscillation)")
        p = prepare(circuit)
        n_in = len(p.ode.inputs)
        ut, uv, un = np.zeros((n_in, 1)), np.zeros((n_in, 1)), np.ones(n_in, np.int64)
        for i, prof in enumerate(p.ode.inputs):
            uv[i, 0] = prof(t_inputs_s)
        self.prepared = dataclasses.replace(p, ut=ut, uv=uv, un=un)
        self.settings = settings
        self.t_inputs_s = float(t_inputs_s)
        self.state_names = list(p.ode.state_names)
        self.valve_names = list(p.ode.valve_names)
        self.switch_index = [int(i) for i in p.sw_idx]
        self.x_open_mm = [float(x) for x in p.sw_xo]
        self.y_start = np.asarray(p.ode.y0, float)
        self.n = len(self.state_names)
        self.steps = 0  # kernel steps (accepted + rejected) of every run so far
        self.runs = 0

    def constants_of(self, circuit: Circuit) -> np.ndarray:
        """The kernel's constants ``k`` of ``circuit``, a circuit of this problem's structure with
        other numbers (a continuation step in Q_in, a damping, a capacitance): what every
        method's ``k`` takes. ParameterError if the structure or a valve's x_open differs (x_open
        is part of the problem, not of k)."""
        from analog.backends.ode.assemble import CircuitOde, assemble

        ode = assemble(circuit)
        assert isinstance(self.prepared.ode, CircuitOde)  # prepare() without kept assembles it
        if ode.structure_key() != self.prepared.ode.structure_key():
            raise ParameterError("constants_of: the circuit's structure differs from the problem's")
        if [float(x) for x in ode.x_open_mm] != self.x_open_mm:
            raise ParameterError("constants_of: a valve's x_open differs (make a new ShootingProblem)")
        return np.array(ode.constants, float)

    # -- the kernel ------------------------------------------------------------------------
    def branch_code(self, y: np.ndarray) -> int:
        """The valve branches at state y (bit j set: valve j open, x above its x_open)."""
        return sum(1 << j for j, (i, xo) in enumerate(zip(self.switch_index, self.x_open_mm)) if y[i] > xo)

    def section(self, valve: str, level_mm: float) -> Section:
        """The section of ``valve`` at ``level_mm`` (mm, above the valve's x_open)."""
        if valve not in self.valve_names:
            raise ParameterError(f"valve: the circuit has no valve {valve!r} (it has {', '.join(self.valve_names)})")
        j = self.valve_names.index(valve)
        if not level_mm > self.x_open_mm[j]:
            raise ParameterError(f"section level {level_mm} mm: must lie above {valve}'s x_open {self.x_open_mm[j]} mm")
        return Section(valve, self.switch_index[j], float(level_mm), self.x_open_mm[j])

    def run(
        self, y0: np.ndarray, duration_s: float, k: np.ndarray | None = None, settings: CompiledSettings | None = None
    ):
        """The kernel from y0 (branches from y0) for ``duration_s`` s: (t s, y states x points).
        ShootingError if the run stops early."""
        from analog.backends.compiled.backend import interruptible, run_kernel
        from analog.backends.compiled.records import KernelStatus

        y0 = np.ascontiguousarray(y0, float)
        p = dataclasses.replace(self.prepared, code0=self.branch_code(y0))
        s = settings or self.settings
        run = interruptible(lambda control: run_kernel(p, float(duration_s), s, control, k=k, y0=y0))
        self.steps += run.stats.attempts
        self.runs += 1
        if run.status != KernelStatus.OK:
            raise ShootingError(
                f"the kernel stopped at t = {run.t_end:.6g} s of {duration_s:.6g} s: {run.status.message}"
            )
        t, y = run.t, run.y
        return t, y

    def end_state(self, y0: np.ndarray, period_s: float, k: np.ndarray | None = None) -> np.ndarray:
        """y(T; y0): the flow map over ``period_s`` s."""
        return self.run(y0, period_s, k)[1][:, -1].copy()

    def field(self, y: np.ndarray, k: np.ndarray | None = None) -> np.ndarray:
        """f(y) on the branches of y (units of the states per s), the inputs frozen."""
        p = self.prepared
        module = p.module
        kk = module.derived(p.k if k is None else np.asarray(k, float))
        u = np.ascontiguousarray(p.uv[:, 0])
        out = np.empty(self.n)
        module.rhs(self.branch_code(y), 0.0, np.ascontiguousarray(y, float), u, kk, out)
        return out

    def scale(self, y: np.ndarray) -> np.ndarray:
        """The finite-difference scale of each state: |y|, at least 1 (kPa or mm)."""
        return np.maximum(np.abs(y), 1.0)

    def monodromy(
        self, y0: np.ndarray, period_s: float, k: np.ndarray | None = None, rel_step: float = FD_REL_STEP
    ) -> np.ndarray:
        """M = dy(T)/dy0 by central differences (2 n runs, step ``rel_step`` of each state's scale)."""
        h = rel_step * self.scale(y0)
        cols = []
        for i in range(self.n):
            e = np.zeros(self.n)
            e[i] = h[i]
            cols.append((self.end_state(y0 + e, period_s, k) - self.end_state(y0 - e, period_s, k)) / (2 * h[i]))
        return np.column_stack(cols)

    # -- the problem for Newton and continuation ---------------------------------------------
    def residual(self, y0: np.ndarray, period_s: float, section: Section, k: np.ndarray | None = None) -> np.ndarray:
        """G(y0, T): n + 1 values, [y(T; y0) - y0 (kPa, mm); y0[section] - level (mm)]."""
        return np.append(self.end_state(y0, period_s, k) - y0, y0[section.index] - section.level_mm)

    def residual_jacobian(
        self,
        y0: np.ndarray,
        period_s: float,
        section: Section,
        k: np.ndarray | None = None,
        rel_step: float = FD_REL_STEP,
        central: bool = False,
    ):
        """(G, J) in one call: G as ``residual``; J the (n+1) x (n+1) Jacobian in (y0, T),
        [[M - I, f(y(T))], [e_i, 0]], M by forward differences (n + 1 runs) or, with
        ``central``, central ones (2 n + 1 runs)."""
        y0 = np.asarray(y0, float)
        yT = self.end_state(y0, period_s, k)
        if central:
            m = self.monodromy(y0, period_s, k, rel_step)
        else:
            h = rel_step * self.scale(y0)
            m = np.empty((self.n, self.n))
            for i in range(self.n):
                e = np.zeros(self.n)
                e[i] = h[i]
                m[:, i] = (self.end_state(y0 + e, period_s, k) - yT) / h[i]
        jac = np.zeros((self.n + 1, self.n + 1))
        jac[: self.n, : self.n] = m - np.eye(self.n)
        jac[: self.n, self.n] = self.field(yT, k)
        jac[self.n, section.index] = 1.0
        g = np.append(yT - y0, y0[section.index] - section.level_mm)
        return g, jac


@dataclass(frozen=True)
class Newton:
    """Newton's result on G(y0, T) = 0: converged or not, why, the last iterate, its residual
    max |y(T) - y0| (kPa, mm), iterations, and the largest condition number of J seen."""

    converged: bool
    message: str
    y0: np.ndarray
    period_s: float
    residual: float
    iterations: int
    condition: float


#: Newton stops when its step is below this, relative to each state's scale and to T: about
#: the reproducibility of the flow map at ``SHOOTING_SETTINGS`` (1e-11) times the few
#: hundred that a cycle's sensitivity multiplies it by
NEWTON_TOL = 1e-9


def newton(
    problem: ShootingProblem,
    y0: np.ndarray,
    period_s: float,
    section: Section,
    k: np.ndarray | None = None,
    max_iter: int = 12,
    tol: float = NEWTON_TOL,
) -> Newton:
    """Newton on the shooting residual from (y0, T); the step is halved while it does not
    reduce |G| (up to 6 times). Never raises for a failed run: it ends the iteration."""
    y, T = np.array(y0, float), float(period_s)
    y[section.index] = section.level_mm  # start on the section
    cond, g_norm = 0.0, np.inf
    for it in range(1, max_iter + 1):
        try:
            g, jac = problem.residual_jacobian(y, T, section, k)
        except ShootingError as exc:
            return Newton(False, f"Newton: {exc}", y, T, g_norm, it, cond)
        g_norm = float(np.max(np.abs(g)))
        cond = max(cond, float(np.linalg.cond(jac)))
        try:
            dz = np.linalg.solve(jac, -g)
        except np.linalg.LinAlgError:
            return Newton(False, "Newton: the shooting Jacobian is singular", y, T, g_norm, it, cond)
        scale = np.append(problem.scale(y), T)
        lam = 1.0
        for _ in range(7):
            y_new, T_new = y + lam * dz[:-1], T + lam * dz[-1]
            if T_new > 0:
                try:
                    g_new = float(np.max(np.abs(problem.residual(y_new, T_new, section, k))))
                except ShootingError:
                    g_new = np.inf
                if g_new < g_norm or np.max(np.abs(lam * dz) / scale) < tol:
                    break
            lam *= 0.5
        else:
            return Newton(
                False, "Newton: no step along the Newton direction reduces the residual", y, T, g_norm, it, cond
            )
        y, T = y_new, T_new
        g_norm = g_new
        if np.max(np.abs(lam * dz) / scale) < tol:
            return Newton(True, f"converged in {it} Newton steps", y, T, g_norm, it, cond)
    return Newton(
        False, f"Newton: not converged in {max_iter} steps (residual {g_norm:.3g})", y, T, g_norm, max_iter, cond
    )


@dataclass(frozen=True)
class Floquet:
    """The Floquet multipliers of a cycle from its monodromy matrix: the nontrivial ones
    (largest modulus first), the trivial one (eigenvector along the flow; 1 exactly, so its
    distance from 1 checks M), and the error of the finite differences (the largest change of
    a multiplier between the step and twice it)."""

    multipliers: tuple
    trivial: complex
    error: float
    monodromy: np.ndarray
    rel_step: float = FD_REL_STEP

    @property
    def stable(self) -> bool:
        """All nontrivial multipliers inside the unit circle."""
        return all(abs(m) < 1 for m in self.multipliers)


def _eig_trivial(m: np.ndarray, flow: np.ndarray):
    """Eigenvalues of m, and the index of the one whose eigenvector is along ``flow``."""
    w, v = np.linalg.eig(m)
    f = flow / np.linalg.norm(flow)
    align = [abs(np.vdot(v[:, i] / np.linalg.norm(v[:, i]), f)) for i in range(len(w))]
    return w, int(np.argmax(align))


def floquet(
    problem: ShootingProblem,
    y0: np.ndarray,
    period_s: float,
    k: np.ndarray | None = None,
    rel_step: float | None = None,
) -> Floquet:
    """The multipliers of the cycle through y0 (on it) of period T: M by central differences
    at ``rel_step`` and at twice it (4 n runs); the error is how far the multipliers move.
    Without ``rel_step`` the steps of FD_STEPS in turn, until the error is below FD_GOOD (the
    one with the smallest error otherwise)."""
    best = None
    for h in FD_STEPS if rel_step is None else (rel_step,):
        fl = _floquet_at(problem, y0, period_s, k, h)
        if best is None or fl.error < best.error:
            best = fl
        if fl.error < FD_GOOD:
            break
    assert best is not None  # FD_STEPS is not empty
    return best


def _floquet_at(problem: ShootingProblem, y0: np.ndarray, period_s: float, k, rel_step: float) -> Floquet:
    m1 = problem.monodromy(y0, period_s, k, rel_step)
    m2 = problem.monodromy(y0, period_s, k, 2 * rel_step)
    flow = problem.field(y0, k) / problem.scale(y0)
    d = problem.scale(y0)
    # eigenvectors compared in scaled coordinates (kPa and mm are not commensurable)
    w1, i1 = _eig_trivial(m1 * (1 / d)[:, None] * d[None, :], flow)
    w2 = list(np.linalg.eigvals(m2))
    error = 0.0
    for w in w1:  # each multiplier to its nearest at twice the step
        j = int(np.argmin([abs(w - z) for z in w2]))
        error = max(error, abs(w - w2.pop(j)))
    rest = sorted((complex(w) for i, w in enumerate(w1) if i != i1), key=lambda z: -abs(z))
    return Floquet(tuple(rest), complex(w1[i1]), float(error), m1, rel_step)


def timed(fn):
    """(fn(), seconds of wall time)."""
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0

"""Numeric functions rendered from ``physics``: values and exact derivatives, per branch.

Each symbolic law is compiled once per (model structure, branch) with sympy's ``lambdify``;
the parameter values are passed as arguments, so a new parameter set costs nothing to compile.
Two flavours: ``math`` for the scalar right-hand side that scipy calls thousands of times, and
``numpy`` for arrays (post-processing, analysis).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from analog.model import physics as ph
from analog.model.params import ValveParams, ValveSystem

_QUANTITIES = ("spring_pressure", "conductance", "flow", "dome_velocity")


@cache
def _compiled(piecewise: bool, branch: str, flavour: str) -> dict[str, Callable]:
    """Compile the branch laws and their partial derivatives (w.r.t. dp and x)."""
    exprs = ph.branch_expressions(piecewise, branch)
    args = (ph.dp, ph.x) + ph.parameter_symbols(piecewise)
    out: dict[str, Callable] = {}
    for name, expr in zip(_QUANTITIES, exprs):
        out[name] = sp.lambdify(args, expr, flavour)
        out[name + "_ddp"] = sp.lambdify(args, sp.diff(expr, ph.dp), flavour)
        out[name + "_dx"] = sp.lambdify(args, sp.diff(expr, ph.x), flavour)
    return out


@dataclass(frozen=True)
class ValveFunctions:
    """Numeric laws of one valve (one ValveParams), in the paper's units.

    Scalar methods (``*_branch``) take the branch explicitly; array methods pick the branch
    from x (closed for x <= x_open), matching the piecewise ngspice expression.
    """

    valve: ValveParams

    def scalar(self, branch: str) -> dict[str, Callable]:
        """Compiled scalar laws of a branch; call as ``f(dp_kpa, x_mm, *self.args)``."""
        return _compiled(self.valve.piecewise, branch, "math")

    @property
    def args(self) -> tuple[float, ...]:
        """Parameter values in the order the compiled functions expect."""
        return ph.parameter_values(self.valve)

    def _array(self, name: str, dp_kpa, x_mm) -> np.ndarray:
        dp_a, x_a = np.broadcast_arrays(np.asarray(dp_kpa, float), np.asarray(x_mm, float))
        out = np.empty(dp_a.shape)
        is_open = x_a > self.valve.x_open_mm
        for branch, mask in ((ph.OPEN, is_open), (ph.CLOSED, ~is_open)):
            if mask.any():
                f = _compiled(self.valve.piecewise, branch, "numpy")[name]
                out[mask] = np.broadcast_to(f(dp_a[mask], x_a[mask], *self.args), out[mask].shape)
        return out

    def evaluate(self, name: str, dp_kpa, x_mm) -> np.ndarray:
        """Any compiled law or derivative by name (``flow``, ``flow_ddp``, ``dome_velocity_dx``,
        ...) on arrays, branch chosen by x as everywhere else."""
        return self._array(name, dp_kpa, x_mm)

    def spring_pressure_kpa(self, x_mm) -> np.ndarray:
        """p_S(x) in kPa (Eqs. 8, 10, 36)."""
        return self._array("spring_pressure", 0.0, x_mm)

    def spring_pressure_slope(self, x_mm) -> np.ndarray:
        """dp_S/dx in kPa/mm (Eq. 24 on each branch)."""
        return self._array("spring_pressure_dx", 0.0, x_mm)

    def conductance(self, x_mm) -> np.ndarray:
        """c_v(x) in SLPM/sqrt(kPa) (Eqs. 13, 37)."""
        return self._array("conductance", 0.0, x_mm)

    def conductance_slope(self, x_mm) -> np.ndarray:
        """dc_v/dx in SLPM/sqrt(kPa)/mm (Eq. 23)."""
        return self._array("conductance_dx", 0.0, x_mm)

    def flow_slpm(self, dp_kpa, x_mm) -> np.ndarray:
        """Orifice flow Q_out = c_v(x) * ssqrt(dp), SLPM (Eq. 4 with the signed root)."""
        return self._array("flow", dp_kpa, x_mm)

    def dome_velocity_mm_s(self, dp_kpa, x_mm) -> np.ndarray:
        """dx/dt = A_v/b (dp - p_S(x)), mm/s (Eq. 15)."""
        return self._array("dome_velocity", dp_kpa, x_mm)


def branch_rhs(system: ValveSystem, branch: str):
    """Right-hand side f(t, [dp, x]) -> [ddp/dt (kPa/s), dx/dt (mm/s)] of the single valve
    (Eqs. 14-15) on one branch, and its analytic Jacobian, both rendered from ``physics``.
    For the phase-plane analysis; transients assemble their ODE from the circuit
    (``backends/ode/assemble``)."""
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
        dp, x = float(y[0]), float(y[1])  # Python floats: overflow raises instead of warning
        try:
            return [(q_in - flow(dp, x, *args)) / c0, vel(dp, x, *args)]
        except OverflowError:
            return nan2

    def jac(t, y):
        dp, x = float(y[0]), float(y[1])
        try:
            return [
                [-flow_ddp(dp, x, *args) / c0, -flow_dx(dp, x, *args) / c0],
                [vel_ddp(dp, x, *args), vel_dx(dp, x, *args)],
            ]
        except OverflowError:
            return [nan2, nan2]

    return rhs, jac

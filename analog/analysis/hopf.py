"""Hopf bifurcations of the open equilibria: location (tr J = 0 with det J > 0) and the first
Lyapunov coefficient l1, whose sign says supercritical (l1 < 0: a small stable cycle is born on
the unstable side) or subcritical (l1 > 0: a small unstable cycle on the stable side).

The second and third derivatives of the vector field come from the same sympy expressions as
everything else (``physics.branch_expressions``), differentiated exactly. l1 follows
Kuznetsov, Elements of Applied Bifurcation Theory, Eq. (3.20), with <p, q> = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from itertools import product

import numpy as np
import sympy as sp

from analog.model import physics as ph
from analog.model.params import ValveSystem
from analog.analysis.equilibria import Equilibrium, jacobian

_C0 = sp.Symbol("c0", positive=True)


@cache
def _derivative_tensors(piecewise: bool):
    """Compiled second and third derivatives of the open-branch field F = (ddp/dt, dx/dt)
    with respect to (dp, x); arguments (dp, x, *parameters, c0)."""
    e = ph.branch_expressions(piecewise, ph.OPEN)
    field = [-e.flow / _C0, e.dome_velocity]  # Q_in drops out of every derivative
    z = (ph.dp, ph.x)
    args = (ph.dp, ph.x) + ph.parameter_symbols(piecewise) + (_C0,)
    d2 = [[[sp.diff(f, z[j], z[k]) for k in range(2)] for j in range(2)] for f in field]
    d3 = [[[[sp.diff(d2[i][j][k], z[m]) for m in range(2)] for k in range(2)] for j in range(2)] for i in range(2)]
    return sp.lambdify(args, d2, "math"), sp.lambdify(args, d3, "math")


def first_lyapunov(system: ValveSystem, dp_kpa: float, x_mm: float) -> tuple[float, float]:
    """(l1, omega) at an open equilibrium whose Jacobian has eigenvalues near +-i omega.

    l1 is evaluated with the Jacobian's imaginary pair even slightly off the Hopf point
    (the real part is ignored), so it can be read at the refined Hopf point.
    """
    v = system.valve
    a = jacobian(system, dp_kpa, x_mm)
    a0 = a - 0.5 * np.trace(a) * np.eye(2)  # the purely imaginary part of the linearisation
    det = float(np.linalg.det(a0))
    if det <= 0:
        raise ValueError("first_lyapunov: no imaginary eigenvalue pair (det J <= 0)")
    omega = math.sqrt(det)
    d2f, d3f = _derivative_tensors(v.piecewise)
    args = (dp_kpa, x_mm) + ph.parameter_values(v) + (system.c0,)
    d2 = np.array(d2f(*args), float)
    d3 = np.array(d3f(*args), float)
    w, vecs = np.linalg.eig(a0)
    iq = int(np.argmax(w.imag))
    q = vecs[:, iq]
    wl, vl = np.linalg.eig(a0.T)
    ip = int(np.argmin(wl.imag))  # A^T p = -i omega p
    p = vl[:, ip]
    p = p / np.conj(np.vdot(p, q))  # so that <p, q> = conj(p) . q = 1

    def bform(u, w_):
        return np.array([sum(d2[i, j, k] * u[j] * w_[k] for j, k in product(range(2), repeat=2)) for i in range(2)])

    def cform(u, w_, r):
        return np.array(
            [sum(d3[i, j, k, m] * u[j] * w_[k] * r[m] for j, k, m in product(range(2), repeat=3)) for i in range(2)]
        )

    qb = np.conj(q)
    term1 = np.vdot(p, cform(q, q, qb))
    term2 = np.vdot(p, bform(q, np.linalg.solve(a0, bform(q, qb))))
    term3 = np.vdot(p, bform(qb, np.linalg.solve(2j * omega * np.eye(2) - a0, bform(q, q))))
    l1 = float(np.real(term1 - 2 * term2 + term3) / (2 * omega))
    return l1, omega


@dataclass(frozen=True)
class HopfPoint:
    """A Hopf bifurcation in parameter ``param`` at ``value``: the equilibrium (mm, kPa, SLPM),
    its frequency omega (rad/s), the first Lyapunov coefficient and 'supercritical' or
    'subcritical'."""

    param: str
    value: float
    x_mm: float
    dp_kpa: float
    q_slpm: float
    omega_rad_s: float
    l1: float
    kind: str

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(self.__dict__)


def hopf_of(system: ValveSystem, eq: Equilibrium, param: str, value: float) -> HopfPoint:
    """Classify the Hopf point at equilibrium ``eq`` of ``system`` (already at the parameter
    value where tr J = 0)."""
    l1, omega = first_lyapunov(system, eq.dp_kpa, eq.x_mm)
    return HopfPoint(
        param, float(value), eq.x_mm, eq.dp_kpa, eq.q_out_slpm, omega, l1, "supercritical" if l1 < 0 else "subcritical"
    )

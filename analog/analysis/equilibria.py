"""Equilibria of Eqs. 14-15 (Eq. 19), the analytic Jacobian (Eq. 22) and its classification.

Works on the physics (``numeric``), never on a netlist. The orifice law is the same signed,
regularised root as in the simulations, so these are exactly the simulated system's equilibria.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import brentq

from analog.model import physics as ph
from analog.model.numeric import ValveFunctions
from analog.model.params import ParameterError, ValveSystem
from analog.model.modes import CLOSED, folds, state_mode
from analog.model.spring import SpringExtrema, spring_extrema  # noqa: F401 -- part of this module's API


@dataclass(frozen=True)
class Equilibrium:
    """A steady state: dome position (mm), pressure difference (kPa), flow (SLPM), the
    Jacobian's eigenvalues (1/s), its determinant and trace, and the classification."""

    x_mm: float
    dp_kpa: float
    q_out_slpm: float
    eigenvalues: tuple[complex, complex]
    det: float
    trace: float
    kind: str
    #: the mode with its stability (``model.modes.state_mode``): "closed", "regulation",
    #: "saddle", "unstable" or "open"; never regulation or open when an eigenvalue grows
    branch: str

    @property
    def stable(self) -> bool:
        """All eigenvalues in the left half plane."""
        return all(ev.real < 0 for ev in self.eigenvalues)


def jacobian(system: ValveSystem, dp_kpa: float, x_mm: float) -> np.ndarray:
    """Analytic Jacobian of (ddp/dt, dx/dt) w.r.t. (dp, x) at a state (Eq. 22), in 1/s and
    kPa/mm/s, mm/kPa/s; rendered from the same expressions as the simulations."""
    return _jacobian(system, dp_kpa, x_mm, *_laws_at(system, x_mm))


def _laws_at(system: ValveSystem, x_mm: float) -> tuple[dict, tuple[float, ...]]:
    """(the scalar laws of the branch at ``x_mm``, their parameter values): closed at or below
    x_open, as everywhere else."""
    fns = ValveFunctions(system.valve)
    return fns.scalar(ph.OPEN if x_mm > system.valve.x_open_mm else ph.CLOSED), fns.args


def _jacobian(system: ValveSystem, dp_kpa: float, x_mm: float, f: dict, a: tuple[float, ...]) -> np.ndarray:
    c0 = system.c0
    return np.array(
        [
            [-f["flow_ddp"](dp_kpa, x_mm, *a) / c0, -f["flow_dx"](dp_kpa, x_mm, *a) / c0],
            [f["dome_velocity_ddp"](dp_kpa, x_mm, *a), f["dome_velocity_dx"](dp_kpa, x_mm, *a)],
        ]
    )


def classify(eigenvalues) -> str:
    """Name a planar equilibrium from its eigenvalues."""
    l1, l2 = eigenvalues
    if abs(l1.imag) > 1e-12 * max(1.0, abs(l1)):
        return "stable spiral" if l1.real < 0 else ("center" if l1.real == 0 else "unstable spiral")
    r1, r2 = sorted([l1.real, l2.real])
    if r1 < 0 < r2:
        return "saddle"
    return "stable node" if r2 < 0 else "unstable node"


def _make(system: ValveSystem, x_mm: float, dp_kpa: float) -> Equilibrium:
    f, a = _laws_at(system, x_mm)  # once for the Jacobian and the flow: a map asks at every point
    jac = _jacobian(system, dp_kpa, x_mm, f, a)
    e1, e2 = sorted(np.linalg.eigvals(jac).astype(complex), key=lambda z: (z.real, z.imag))  # of a 2 x 2 J
    ev = (e1, e2)
    q = float(f["flow"](dp_kpa, x_mm, *a))
    return Equilibrium(
        x_mm,
        dp_kpa,
        q,
        ev,
        float(np.linalg.det(jac)),
        float(np.trace(jac)),
        classify(ev),
        state_mode(system.valve, x_mm, ev),
    )


def equilibria(system: ValveSystem) -> list[Equilibrium]:
    """All equilibria for the system's Q_in, ordered by x (Eq. 19 on the open branch; for
    Q_in = 0 the closed rest state x = -h0, dp = 0)."""
    v = system.valve
    if system.q_in_slpm == 0:
        return [_make(system, -v.h0_mm, 0.0)]
    # the positions do not depend on the damping (Eq. 19 has none); their stability does
    key = (tuple(getattr(v, f.name) for f in fields(v) if f.name != "damping"), system.q_in_slpm)
    if key not in _POSITIONS:
        if len(_POSITIONS) > 4096:
            _POSITIONS.clear()
        _POSITIONS[key] = _positions(system)
    return [_make(system, xe, dpe) for xe, dpe in _POSITIONS[key]]


_POSITIONS: dict[tuple, list[tuple[float, float]]] = {}


def _positions(system: ValveSystem) -> list[tuple[float, float]]:
    """(x mm, dp kPa) of every open equilibrium of Eq. 19, ordered by x."""
    v = system.valve
    fns = ValveFunctions(v)
    f, a = fns.scalar(ph.OPEN), fns.args
    x_snap_min = spring_extrema(v, ph.OPEN).x_min_mm

    def residual(xi: float) -> float:
        return f["flow"](f["spring_pressure"](0.0, xi, *a), xi, *a) - system.q_in_slpm

    lo = v.x_open_mm + 1e-9
    hi = max(x_snap_min, v.x_open_mm) + 4 * v.h0_mm
    # the folds split Q_eq(x) into monotone pieces: with them on the grid the two roots beside
    # a fold are bracketed however close to the fold Q_in lies
    fo = folds(v)
    at_folds = [xf for xf in (fo.x_plus_mm, fo.x_minus_mm) if xf is not None and xf > lo] if fo.coexistence else []
    xs = np.unique(np.concatenate([np.linspace(lo, hi, 6001), at_folds]))
    # the scan on arrays (numpy's laws, on the open branch as ``f``: every x is above x_open;
    # 6001 scalar calls were 20 ms per Q_in, every new Q_in of a map); each bracket's ends are
    # then checked with the scalar law brentq solves, which may round the other way beside a root
    rs = fns.flow_slpm(fns.spring_pressure_kpa(xs), xs) - system.q_in_slpm
    found = []
    last = len(xs) - 1
    for i in (int(j) for j in np.flatnonzero(np.sign(rs[:-1]) * np.sign(rs[1:]) < 0)):
        left, right = float(xs[i]), float(xs[i + 1])
        if np.sign(residual(left)) * np.sign(residual(right)) >= 0:  # a root within rounding of an end
            left, right = float(xs[max(i - 1, 0)]), float(xs[min(i + 2, last)])
        xe = brentq(residual, left, right, xtol=1e-13, rtol=1e-14)
        dpe = float(f["spring_pressure"](0.0, xe, *a))
        found.append((float(xe), dpe))
    return found


def stable_open_equilibrium(system: ValveSystem) -> Equilibrium:
    """The stable open equilibrium for this Q_in (the one of lowest x, i.e. the regulation
    mode, when several are stable). Raises ParameterError when there is none."""
    stable = [e for e in equilibria(system) if e.stable and e.branch != CLOSED]
    if not stable:
        raise ParameterError(
            f"start: no stable open equilibrium at Q_in = {system.q_in_slpm} SLPM with damping "
            f"{system.valve.damping} N s/mm; use --start closed or give --dp0/--x0"
        )
    return stable[0]

"""A segment's variational equations integrated in compiled code: scipy's DOP853, step for step.

The segment flow (``hybrid.segment_flow``) integrates z = [y, Φ (n x n), S (n x p)] with
z' = [f(y), f_y Φ, f_y S + f_μ · dμ/dm] over a fixed duration, with no events. Through scipy's
``solve_ivp`` every right-hand side costs ~100-200 µs of Python (three lambdified calls, array
building, and scipy's own bookkeeping per stage), so a fold curve of cycles spent nearly all its
time there. Here the same algorithm runs in numba: scipy's ``DOP853`` (its coefficients, its
initial step, its error norm of the 5th- and 3rd-order estimates, its step-size control and its
7th-order dense output), so the steps and results are scipy's to rounding.

The field comes in as ``parts``, a first-class function of type ``PARTS`` (the rates, their
Jacobian and their parameter derivatives of one branch combination, generated from the family's
sympy expressions by ``segment_code``): this module is compiled once, for every circuit and
combination, and each combination compiles only its own small ``parts``.

Units: as the family's (states kPa and mm, time s).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types
from scipy.integrate._ivp import dop853_coefficients as _dop

_NS = _dop.N_STAGES  # 12 stages, the 13th is the new point's rate
_A = np.ascontiguousarray(_dop.A)  # the extended tableau (16 x 16): 3 more stages for dense output
_B = np.ascontiguousarray(_dop.B)
_C = np.ascontiguousarray(_dop.C)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)
_D = np.ascontiguousarray(_dop.D)
_NX = _dop.N_STAGES_EXTENDED
_NP = _dop.INTERPOLATOR_POWER
#: as scipy's RungeKutta: safety factor and bounds of a step-size change
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_EXPONENT = -1.0 / 8.0  # -1 / (the error estimator's order 7 + 1), as scipy's

#: ``integrate``'s status: finished, or a step below the spacing of the floats near t
OK, TOO_SMALL_STEP = 0, 1
#: rows of a step's dense-output coefficients F (``integrate`` returns them flat, row-major)
DENSE_ROWS = _NP

_V, _M = types.float64[::1], types.float64[:, ::1]
#: the signature of ``parts(z, c, w)``: into w the rates f (n), then their Jacobian (n x n,
#: row-major), then d f / d μ_g (n x G, row-major; summed over each parameter's constants), at
#: the state z[:n] with the constants c = (inputs..., constants...): one array, since every
#: array argument of a call through a function pointer costs as much as a small field
PARTS_SIGNATURE = types.void(_V, _V, _V)
PARTS = types.FunctionType(PARTS_SIGNATURE)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _rhs(parts, z, c, scale, n, p, g, w, out):
    """The augmented right-hand side into ``out`` (w: room for ``parts``' output); all NaN where
    the field is not finite (as the Python path, whose math errors become NaN)."""
    parts(z, c, w)
    jac = n  # where the Jacobian starts in w
    fmu = n + n * n  # and the parameter derivatives
    for i in range(n):
        out[i] = w[i]
        for m in range(n):
            acc = 0.0
            for j in range(n):
                acc += w[jac + i * n + j] * z[n + j * n + m]
            out[n + i * n + m] = acc
        for m in range(p):
            acc = 0.0
            for j in range(n):
                acc += w[jac + i * n + j] * z[n + n * n + j * p + m]
            out[n + n * n + i * p + m] = acc + w[fmu + i * g + m] * scale[m]
    for i in range(out.shape[0]):
        if not math.isfinite(out[i]):
            for j in range(out.shape[0]):
                out[j] = math.nan
            break


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _rms(x):
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * x[i]
    return math.sqrt(s / x.shape[0])


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _stage(K, s, y, h, out):
    """out = y + h Σ_j<s A[s, j] K[j]: the state of stage s (scipy's rk_step)."""
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(s):
            acc += K[j, i] * _A[s, j]
        out[i] = y[i] + acc * h


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _grown(a, rows):
    """``a`` (2-D) with room for twice as many rows, the first ``rows`` kept."""
    b = np.empty((2 * a.shape[0], a.shape[1]))
    for r in range(rows):
        for i in range(a.shape[1]):
            b[r, i] = a[r, i]
    return b


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _error_norm(K, y, ynew, h, rtol, atol):
    """scipy's DOP853 error norm, from the 5th- and 3rd-order estimates."""
    dim = y.shape[0]
    n5, n3 = 0.0, 0.0
    for i in range(dim):
        sc = atol + max(abs(y[i]), abs(ynew[i])) * rtol
        a5, a3 = 0.0, 0.0
        for j in range(_NS + 1):
            a5 += K[j, i] * _E5[j]
            a3 += K[j, i] * _E3[j]
        n5 += (a5 / sc) * (a5 / sc)
        n3 += (a3 / sc) * (a3 / sc)
    if n5 == 0 and n3 == 0:
        return 0.0
    return abs(h) * n5 / math.sqrt((n5 + 0.01 * n3) * dim)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _dense(K, y, ynew, h, row):
    """scipy's Dop853DenseOutput coefficients F (7 x dim, row-major into ``row``) of the step
    from y to ynew, from its stages K (the three extra ones included)."""
    dim = y.shape[0]
    for i in range(dim):
        delta = ynew[i] - y[i]
        row[i] = delta
        row[dim + i] = h * K[0, i] - delta
        row[2 * dim + i] = 2 * delta - h * (K[_NS, i] + K[0, i])
        for r in range(_NP - 3):
            acc = 0.0
            for j in range(_NX):
                acc += _D[r, j] * K[j, i]
            row[(3 + r) * dim + i] = h * acc


@nb.njit(
    types.Tuple((types.int64, _V, _M, _M, _M, types.int64))(
        PARTS,
        _V,
        types.float64,
        _V,
        _V,
        types.int64,
        types.int64,
        types.int64,
        types.float64,
        types.float64,
        types.boolean,
    ),
    cache=True,
    nogil=True,
    error_model="numpy",
)
def integrate(parts, z0, t_bound, c, scale, n, p, g, rtol, atol, dense):
    """Integrate the augmented system from z0 over [0, t_bound] (s) as scipy's DOP853, the field
    from ``parts`` (a ``PARTS``); n states, p traced parameters (their dμ/dm in ``scale``), g
    parameters that ``parts`` differentiates in.

    Returns (status, z at the end, the step times (m + 1, 1), each step's start z (m x dim) and
    dense-output coefficients (m x 7 dim, F row-major; no rows without ``dense``), right-hand
    sides evaluated)."""
    dim = z0.shape[0]
    w = np.empty(n + n * n + n * g)
    K = np.empty((_NX, dim))
    ytmp = np.empty(dim)
    y = z0.copy()
    ynew = np.empty(dim)
    fcur = np.empty(dim)
    ts = np.empty((64, 1))
    yold = np.empty((64, dim))
    F = np.empty((64 if dense else 1, _NP * dim))
    _rhs(parts, y, c, scale, n, p, g, w, fcur)
    nfev = 1
    t = 0.0
    ts[0, 0] = 0.0
    m = 0
    # scipy's select_initial_step (error estimator order 7)
    for i in range(dim):
        sc = atol + abs(y[i]) * rtol
        ytmp[i] = y[i] / sc
        ynew[i] = fcur[i] / sc
    d0, d1 = _rms(ytmp), _rms(ynew)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_bound)
    for i in range(dim):
        ytmp[i] = y[i] + h0 * fcur[i]
    _rhs(parts, ytmp, c, scale, n, p, g, w, K[1])
    nfev += 1
    for i in range(dim):
        ytmp[i] = (K[1, i] - fcur[i]) / (atol + abs(y[i]) * rtol)
    d2 = _rms(ytmp) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(min(100 * h0, h1), t_bound)
    while t < t_bound:
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        accepted, rejected = False, False
        h = 0.0
        t_new = t
        while not accepted:
            if h_abs < min_step:
                return TOO_SMALL_STEP, y, ts[: m + 1], yold[:m], F[: m if dense else 0], nfev
            t_new = t + h_abs
            if t_new - t_bound > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            # scipy's rk_step: K[0] the current rate, K[12] the new point's
            for i in range(dim):
                K[0, i] = fcur[i]
            for s in range(1, _NS):
                _stage(K, s, y, h, ytmp)
                _rhs(parts, ytmp, c, scale, n, p, g, w, K[s])
            for i in range(dim):
                acc = 0.0
                for j in range(_NS):
                    acc += K[j, i] * _B[j]
                ynew[i] = y[i] + h * acc
            _rhs(parts, ynew, c, scale, n, p, g, w, K[_NS])
            nfev += _NS
            error_norm = _error_norm(K, y, ynew, h, rtol, atol)
            if error_norm < 1:
                if error_norm == 0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * error_norm**_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                # NaN compares as not below 1 and shrinks the step by MIN_FACTOR, as in scipy
                factor = _SAFETY * error_norm**_EXPONENT
                h_abs *= factor if factor > _MIN_FACTOR else _MIN_FACTOR
                rejected = True
        if m + 1 == ts.shape[0]:
            ts = _grown(ts, m + 1)
            yold = _grown(yold, m)
            if dense:
                F = _grown(F, m)
        for i in range(dim):
            yold[m, i] = y[i]
        if dense:
            # scipy's Dop853DenseOutput: three more stages, then the interpolant's coefficients
            for s in range(_NS + 1, _NX):
                _stage(K, s, y, h, ytmp)
                _rhs(parts, ytmp, c, scale, n, p, g, w, K[s])
            nfev += _NX - _NS - 1
            _dense(K, y, ynew, h, F[m])
        m += 1
        t = t_new
        ts[m, 0] = t
        for i in range(dim):
            y[i] = ynew[i]
            fcur[i] = K[_NS, i]
    return OK, y, ts[: m + 1], yold[:m], F[: m if dense else 0], nfev

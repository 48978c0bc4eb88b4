"""The first Lyapunov coefficient of a Hopf point of any dimension, from the exact second and third
derivatives of the field (``family.derivative_tensors``).

Kuznetsov, *Elements of Applied Bifurcation Theory* (3rd ed.), Sec. 3.5 and 8.7: with
A q = iω q, Aᵀ p = −iω p, ⟨q, q⟩ = 1, ⟨p, q⟩ = p̄ · q = 1, B and C the second and third derivatives,

    l1 = Re[⟨p, C(q, q, q̄)⟩ − 2⟨p, B(q, A⁻¹ B(q, q̄))⟩ + ⟨p, B(q̄, (2iω − A)⁻¹ B(q, q))⟩] / (2ω).

Its size depends on the normalisation of q (z' = iωz + σ z|z|² in z = x + iy gives l1 = 2σ/ω
with ⟨q, q⟩ = 1); its sign does not: l1 < 0: supercritical (a stable cycle is born), l1 > 0:
subcritical (an unstable one).
Units: l1 in the field's units (for the valve: kPa, mm and s mixed), a likewise.
"""

from __future__ import annotations

import numpy as np


def _b(tensor: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.einsum("ijk,j,k->i", tensor, x, y)


def _c(tensor: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    return np.einsum("ijkl,j,k,l->i", tensor, x, y, z)


def hopf_pair(a: np.ndarray) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(ω, q, p) of the eigenvalue pair closest to the imaginary axis of ``a`` when it is a
    complex pair: A q = iω q, Aᵀ p = −iω p, p̄ · q = 1; None for a real pair."""
    ev, vec = np.linalg.eig(a)
    i = int(np.argmin(np.abs(ev.real) + 1e-300 * np.arange(len(ev))))
    candidates = [j for j in range(len(ev)) if ev[j].imag > 0]
    if not candidates:
        return None
    i = min(candidates, key=lambda j: abs(ev[j].real))
    omega = float(ev[i].imag)
    q = vec[:, i]
    evt, vect = np.linalg.eig(a.T)
    k = int(np.argmin(np.abs(evt - np.conj(ev[i]))))
    p = vect[:, k]
    p = p / np.conj(np.vdot(p, q))  # p̄ · q = 1
    return omega, q, p


def first_lyapunov(a: np.ndarray, second: np.ndarray, third: np.ndarray) -> tuple[float, float]:
    """(l1, ω) at a Hopf point with Jacobian ``a`` and derivative tensors (see the module
    docstring); NaN when ``a`` has no complex pair."""
    pair = hopf_pair(a)
    if pair is None:
        return float("nan"), float("nan")
    omega, q, p = pair
    n = a.shape[0]
    qb = np.conj(q)
    bqqb = _b(second, q, qb)
    bqq = _b(second, q, q)
    term = (
        np.vdot(p, _c(third, q, q, qb))
        - 2 * np.vdot(p, _b(second, q, np.linalg.solve(a, bqqb)))
        + np.vdot(p, _b(second, qb, np.linalg.solve(2j * omega * np.eye(n) - a, bqq)))
    )
    return float(term.real / (2 * omega)), omega

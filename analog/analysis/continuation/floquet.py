"""A cycle's Floquet multipliers and the test functions read from them, one definition for every
cycle continuation (shooting, the switching sequence's segments, the cycles born at Hopf points):
the nontrivial multipliers of a monodromy matrix, the period-doubling and torus tests, and when a
located sign change is the bifurcation it names."""

from __future__ import annotations

import math

import numpy as np

#: A turn of the branch (the LPC test's sign change) is a fold of cycles only with a multiplier
#: this close to +1 (a PD only with one this close to −1); otherwise the flow map stopped being
#: smooth there (a switching sequence changing, a crossing turning tangent).
LPC_MULTIPLIER_TOL = 0.05


def nontrivial_multipliers(m: np.ndarray, flow: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """M's eigenvalues without the trivial one, in scaled states: those of M on the complement
    of the flow direction f (M f = f, so in an orthonormal basis [f, Q] M is block triangular and
    the others are the eigenvalues of Qᵀ M Q). Not by picking the eigenvector most nearly along
    f: when the cycle contracts strongly M is far from normal and its eigenvectors all lean
    towards the fastest state, so that choice can drop a nontrivial multiplier and keep the 1."""
    ms = m * (1 / scale)[:, None] * scale[None, :]
    f = flow / scale
    basis, _ = np.linalg.qr(np.column_stack([f / np.linalg.norm(f), np.eye(len(f))]))
    rest = basis[:, 1 : len(f)]
    return np.linalg.eigvals(rest.T @ ms @ rest)


def multiplier_tests(mu: np.ndarray) -> dict[str, float]:
    """The test functions of the nontrivial multipliers ``mu``: PD = ∏(μ_i + 1) (a zero: a
    multiplier at −1) and NS = ∏_{i<j}(μ_i μ_j − 1) (a zero: a pair of product 1), NaN where
    there are too few multipliers. An unstable cycle's multipliers reach 1e40 and more: their
    products overflow to inf quietly, and no sign change is located across an inf or a NaN."""
    with np.errstate(over="ignore", invalid="ignore"):
        pd = float(np.prod(mu + 1).real) if len(mu) else math.nan
        ns = (
            float(np.prod([mu[i] * mu[j] - 1 for i in range(len(mu)) for j in range(i + 1, len(mu))]).real)
            if len(mu) > 1
            else math.nan
        )
    return {"PD": pd, "NS": ns}


def near(mu: np.ndarray, value: float) -> bool:
    """A multiplier within ``LPC_MULTIPLIER_TOL`` of ``value`` (+1: a fold; −1: a period doubling)."""
    return bool(np.any(np.isfinite(mu) & (np.abs(mu - value) < LPC_MULTIPLIER_TOL)))


def is_torus(mu: np.ndarray) -> bool:
    """A complex pair on the unit circle (to 1e-3): an NS sign change is a torus point; a real
    pair of product 1 is a neutral saddle cycle, no bifurcation."""
    return any(abs(z.imag) > 1e-9 and abs(abs(z) - 1) < 1e-3 for z in mu)

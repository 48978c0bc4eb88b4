"""``analysis.global_sensitivity``, the SALib wrapper, on functions whose indices are known
analytically: the Ishigami function (Sobol' S1 and ST) and a linear model (S1 = ST = the
share of each term's variance; Morris mu* = |slope| x interval width, sigma = 0). Each is
vectorised, so a few thousand points cost milliseconds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analog.analysis.global_sensitivity import check_base_samples, morris_points, morris_screening, sobol, sobol_points
from analog.model.params import ParameterError

A, B = 7.0, 0.1
ISHIGAMI = [("x1", -math.pi, math.pi), ("x2", -math.pi, math.pi), ("x3", -math.pi, math.pi)]


def ishigami(x: np.ndarray) -> np.ndarray:
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices() -> tuple[list[float], list[float]]:
    """S1 and ST of the Ishigami function (Saltelli et al. 2008, Global Sensitivity Analysis)."""
    v1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = 8 * B**2 * math.pi**8 / 225
    v = v1 + v2 + v13
    return [v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v]


def test_ishigami_indices_lie_within_their_confidence_intervals():
    s1, st = ishigami_indices()
    assert s1 == pytest.approx([0.3139, 0.4424, 0.0], abs=1e-4)  # the textbook's values
    assert st == pytest.approx([0.5576, 0.4424, 0.2437], abs=1e-4)
    res = sobol(ISHIGAMI, ishigami, 1024, seed=0)
    assert res.names == ("x1", "x2", "x3") and res.n_base == 1024 and res.n_points == 1024 * 5
    for i in range(3):
        assert abs(res.s1[i] - s1[i]) <= res.s1_conf[i], (i, res.s1[i], res.s1_conf[i])
        assert abs(res.st[i] - st[i]) <= res.st_conf[i], (i, res.st[i], res.st_conf[i])
    # the intervals are narrow enough to tell x1's S1 (0.31) from its ST (0.56): not vacuous
    assert max(res.s1_conf + res.st_conf) < 0.1
    # and they narrow as the base sample grows (about as 1/sqrt(N))
    finer = sobol(ISHIGAMI, ishigami, 4096, seed=0)
    assert all(f < c for f, c in zip(finer.st_conf, res.st_conf))


SLOPES = (3.0, 1.0, -0.5)
LINEAR = [("a", 0.0, 1.0), ("b", 0.0, 2.0), ("c", -1.0, 1.0)]


def linear(x: np.ndarray) -> np.ndarray:
    return x @ np.array(SLOPES) + 2.0


def test_a_linear_model_has_its_analytic_sobol_and_morris_indices():
    # uniform on [lo, hi]: variance (hi - lo)^2 / 12, so the term k has variance s_k^2 (hi - lo)^2 / 12
    parts = [s**2 * (hi - lo) ** 2 / 12 for s, (_, lo, hi) in zip(SLOPES, LINEAR)]
    share = [p / sum(parts) for p in parts]  # 0.643, 0.286, 0.071; no interactions: S1 = ST
    res = sobol(LINEAR, linear, 256, seed=3)
    for i in range(3):
        assert abs(res.s1[i] - share[i]) <= res.s1_conf[i]
        assert abs(res.st[i] - share[i]) <= res.st_conf[i]
    m = morris_screening(LINEAR, linear, 16, seed=3)
    assert m.n_trajectories == 16 and m.n_points == 16 * 4
    widths = [hi - lo for _, lo, hi in LINEAR]
    assert m.mu == pytest.approx([s * w for s, w in zip(SLOPES, widths)], rel=1e-9)  # 3, 2, -1: signed
    assert m.mu_star == pytest.approx([abs(s) * w for s, w in zip(SLOPES, widths)], rel=1e-9)
    assert max(m.sigma) < 1e-9  # the same effect everywhere in the box


def test_the_seed_makes_points_and_intervals_reproducible():
    a, b = sobol(ISHIGAMI, ishigami, 64, seed=0), sobol(ISHIGAMI, ishigami, 64, seed=0)
    assert a == b  # the bootstrap too (SALib leaves seed 0 to numpy's global state unless shifted)
    assert not np.array_equal(sobol_points(ISHIGAMI, 64, 0), sobol_points(ISHIGAMI, 64, 1))
    assert np.array_equal(morris_points(ISHIGAMI, 8, 5), morris_points(ISHIGAMI, 8, 5))
    x = sobol_points(ISHIGAMI, 64, 0)
    assert x.shape == (64 * 5, 3) and x.min() >= -math.pi and x.max() <= math.pi


@pytest.mark.parametrize("n", [0, 4, 8, 1024])
def test_base_samples_that_are_powers_of_two_pass(n):
    check_base_samples(n)


@pytest.mark.parametrize("n", [-4, 1, 2, 3, 6, 30, 100])
def test_other_base_samples_are_refused(n):
    with pytest.raises(ParameterError, match="power of 2"):
        check_base_samples(n)

"""Global sensitivity indices of an output over a box of independent uniform parameters, by
SALib: Sobol' first-order and total indices on Saltelli's sampling (with bootstrap confidence
intervals) and Morris screening (mu*, sigma of the elementary effects).

The model is any batch evaluator ``evaluate(points) -> values`` (points an (m, d) array in the
parameters' own units, one row a point); this module knows nothing of the valve, so it can be
checked on functions whose indices are known analytically. SALib (and the pandas it loads) is
imported inside the functions that use it: importing this module costs only numpy.

- Sobol' (``SALib.sample.sobol`` / ``SALib.analyze.sobol``, second order off): base sample N
  (a power of 2, for the balance of the Sobol' sequence), N (d + 2) points. S1_i is the share
  of the output's variance that parameter i explains alone, ST_i the share it has a part in
  (alone or with others); ST_i - S1_i is its interactions. Both are estimates: small N gives
  values a little below 0 or above 1, the confidence half-widths say how far to trust them.
- Morris (``SALib.sample.morris`` / ``SALib.analyze.morris``): N trajectories on a grid of
  ``MORRIS_LEVELS`` levels, N (d + 1) points. An elementary effect is the output's change over
  a step of 2/3 of the interval divided by that fraction, so mu* (the mean of its absolute
  value) is in output units per full interval; sigma (its standard deviation) is large where
  the effect depends on where in the box one is (a bend or interactions).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from analog.model.params import ParameterError

#: confidence level of the bootstrap intervals (SALib's default)
CONF_LEVEL = 0.95
#: bootstrap resamples for the confidence intervals (SALib's default)
RESAMPLES = 100
#: levels of the Morris grid: 4 with a step of 2/3 of the interval (SALib's default, Saltelli's advice)
MORRIS_LEVELS = 4

Bounds = Sequence[tuple[str, float, float]]
Evaluate = Callable[[np.ndarray], np.ndarray]


def check_base_samples(n: int) -> None:
    """ParameterError unless ``n`` is 0 (no global indices) or a power of 2 >= 4: the Sobol'
    sequence keeps its balance only at powers of 2, and the bootstrap needs a few points."""
    if n != 0 and (n < 4 or n & (n - 1)):
        raise ParameterError(
            f"samples: must be 0 or a power of 2 >= 4 (the base of Saltelli's Sobol' "
            f"sequence and the Morris trajectories), got {n}"
        )


def _problem(bounds: Bounds) -> dict:
    return {
        "num_vars": len(bounds),
        "names": [b[0] for b in bounds],
        "bounds": [[float(b[1]), float(b[2])] for b in bounds],
    }


def _bootstrap_seed(seed: int) -> int:
    # SALib's Sobol' analysis seeds its bootstrap only for a truthy seed ("if seed:"), so seed 0
    # would leave the confidence intervals to numpy's global state: shift by one
    return int(seed) + 1


def _floats(si) -> Callable[[str], tuple[float, ...]]:
    return lambda key: tuple(float(v) for v in si[key])


@dataclass(frozen=True)
class SobolIndices:
    """Sobol' indices of one output, each tuple in the order of ``names``: first-order S1 and
    total ST (shares of the output's variance, dimensionless) with the half-widths of their
    ``conf_level`` bootstrap intervals; the base sample ``n_base`` and points evaluated."""

    names: tuple[str, ...]
    s1: tuple[float, ...]
    s1_conf: tuple[float, ...]
    st: tuple[float, ...]
    st_conf: tuple[float, ...]
    n_base: int
    n_points: int
    conf_level: float = CONF_LEVEL


@dataclass(frozen=True)
class MorrisIndices:
    """Morris screening of one output, each tuple in the order of ``names``: mu (mean
    elementary effect, signed), mu* (mean of its absolute value) with the half-width of its
    bootstrap interval, and sigma (its standard deviation), all in output units per full
    interval of the parameter; ``n_trajectories`` on a grid of ``levels`` levels."""

    names: tuple[str, ...]
    mu: tuple[float, ...]
    mu_star: tuple[float, ...]
    mu_star_conf: tuple[float, ...]
    sigma: tuple[float, ...]
    n_trajectories: int
    n_points: int
    levels: int = MORRIS_LEVELS


def sobol_points(bounds: Bounds, n: int, seed: int) -> np.ndarray:
    """Saltelli's points for base sample ``n`` (a power of 2): an (n (d + 2), d) array in the
    parameters' units, from a scrambled Sobol' sequence seeded with ``seed``."""
    check_base_samples(n)
    from SALib.sample import sobol

    return sobol.sample(_problem(bounds), n, calc_second_order=False, scramble=True, seed=seed)


def sobol_indices(bounds: Bounds, y: np.ndarray, seed: int) -> SobolIndices:
    """S1 and ST from the values ``y`` at ``sobol_points(bounds, n, seed)`` (all finite, not
    all equal), with bootstrap intervals seeded from ``seed``."""
    from SALib.analyze import sobol

    y = np.asarray(y, dtype=float)
    d = len(bounds)
    si = sobol.analyze(
        _problem(bounds),
        y,
        calc_second_order=False,
        num_resamples=RESAMPLES,
        conf_level=CONF_LEVEL,
        seed=_bootstrap_seed(seed),
    )
    tup = _floats(si)
    return SobolIndices(
        names=tuple(b[0] for b in bounds),
        s1=tup("S1"),
        s1_conf=tup("S1_conf"),
        st=tup("ST"),
        st_conf=tup("ST_conf"),
        n_base=len(y) // (d + 2),
        n_points=len(y),
    )


def morris_points(bounds: Bounds, n: int, seed: int) -> np.ndarray:
    """``n`` Morris trajectories: an (n (d + 1), d) array in the parameters' units, on a grid
    of ``MORRIS_LEVELS`` levels, seeded with ``seed``."""
    check_base_samples(n)
    from SALib.sample import morris

    return morris.sample(_problem(bounds), n, num_levels=MORRIS_LEVELS, seed=seed)


def morris_indices(bounds: Bounds, x: np.ndarray, y: np.ndarray, seed: int) -> MorrisIndices:
    """mu, mu*, sigma from the values ``y`` at the points ``x = morris_points(bounds, n, seed)``
    (all finite), with the bootstrap interval of mu* seeded from ``seed``."""
    from SALib.analyze import morris

    y = np.asarray(y, dtype=float)
    si = morris.analyze(
        _problem(bounds),
        np.asarray(x, dtype=float),
        y,
        num_resamples=RESAMPLES,
        conf_level=CONF_LEVEL,
        num_levels=MORRIS_LEVELS,
        seed=_bootstrap_seed(seed),
    )
    tup = _floats(si)
    return MorrisIndices(
        names=tuple(b[0] for b in bounds),
        mu=tup("mu"),
        mu_star=tup("mu_star"),
        mu_star_conf=tup("mu_star_conf"),
        sigma=tup("sigma"),
        n_trajectories=len(y) // (len(bounds) + 1),
        n_points=len(y),
    )


def sobol(bounds: Bounds, evaluate: Evaluate, n: int, seed: int = 0) -> SobolIndices:
    """Sobol' S1 and ST of ``evaluate`` over the box ``bounds`` ((name, lo, hi), each
    parameter uniform and independent) with base sample ``n``: one batch call of ``evaluate``
    on all n (d + 2) points."""
    x = sobol_points(bounds, n, seed)
    return sobol_indices(bounds, evaluate(x), seed)


def morris_screening(bounds: Bounds, evaluate: Evaluate, n: int, seed: int = 0) -> MorrisIndices:
    """Morris mu, mu*, sigma of ``evaluate`` over the box ``bounds`` with ``n`` trajectories:
    one batch call of ``evaluate`` on all n (d + 1) points."""
    x = morris_points(bounds, n, seed)
    return morris_indices(bounds, x, evaluate(x), seed)

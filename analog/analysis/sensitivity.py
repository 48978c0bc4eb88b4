"""Sensitivity of the paper's numbers to its constants: for one output (b_min,
psi_cusp, the folds Q+/Q-, Q-_reg, the fold of limit cycles, the period, the regulation
pressure) and a box of parameter ranges (by default the rounding interval of each constant the
table prints, ``model.printed``), the output's range over the box, its local derivatives and
the parameter that dominates it.

Method, as the output states it:

- range: the output at the nominal point, at both ends of every parameter's interval (others
  nominal), at the 2^d corners of the box (when d <= ``MAX_CORNER_DIM``) and at the points of
  the global indices below; min and max over those that give a value;
- derivatives: central differences at the nominal point with steps h = the half-width of the
  interval and h/2, combined by Richardson extrapolation (4 D(h/2) - D(h))/3, with
  |D(h/2) - D(h)|/3 as the error estimate (large when the output bends inside the interval);
  reported as dy/dp, as the elasticity d ln y/d ln p and as the change over one half-width;
- dominance: the span |y(hi) - y(lo)| of each one-at-a-time variation and its share of the
  box's range;
- global indices (``global_sensitivity``, SALib; each parameter uniform and independent over
  its interval): Sobol' first-order and total indices on Saltelli's sampling with base N
  (N (d + 2) points) and their bootstrap confidence intervals, and Morris mu*, sigma from N
  trajectories (N (d + 1) points), both seeded; none where a point of theirs gives no value
  or the output does not vary.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analog.model.params import ParameterError, ValveSystem
from analog.model.printed import TABLES, printed_interval
from analog.model.vocabulary import canonical, value_of, with_values
from analog.analysis.global_sensitivity import (
    CONF_LEVEL,
    MORRIS_LEVELS,
    MorrisIndices,
    SobolIndices,
    check_base_samples,
    morris_indices,
    morris_points,
    sobol_indices,
    sobol_points,
)
from analog.analysis.sensitivity_outputs import Output, output_named
from analog.analysis.trajectory import FlowSettings

#: corners of the box are sampled up to this many parameters (2^7 = 128 evaluations)
MAX_CORNER_DIM = 7


def parameter_field(name: str) -> str:
    """The canonical name of a parameter (``model.vocabulary``, the one resolver)."""
    return canonical(name)


# --- parameter ranges ----------------------------------------------------------------------


@dataclass(frozen=True)
class ParamRange:
    """One parameter of the box: its nominal value, interval (units of its field) and where
    the interval comes from."""

    name: str
    nominal: float
    lo: float
    hi: float
    source: str

    @property
    def half_width(self) -> float:
        """Half the interval's width (units of the field)."""
        return 0.5 * (self.hi - self.lo)


def parse_param(text: str) -> tuple[str, float | None, float | None]:
    """``NAME`` or ``NAME=LO:HI`` -> (field, lo, hi), lo/hi None without a range."""
    name, sep, rng = text.partition("=")
    key = parameter_field(name.strip())
    if not sep:
        return key, None, None
    lo_text, colon, hi_text = rng.partition(":")
    try:
        if not colon:
            raise ValueError
        lo, hi = float(lo_text), float(hi_text)
    except ValueError:
        raise ParameterError(f"param: expected NAME or NAME=LO:HI, got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise ParameterError(f"param {key}: need finite LO < HI, got {text!r}")
    return key, lo, hi


def default_names(model: str, output: Output) -> list[str]:
    """The printed constants of the model's table that ``output`` depends on."""
    return [k for k in TABLES[model] if k != "A_v" and k not in output.ignores]


def make_ranges(
    system: ValveSystem, model: str, specs: list[tuple[str, float | None, float | None]]
) -> list[ParamRange]:
    """ParamRanges for ``specs`` ((field, lo, hi), lo/hi None for the rounding interval of the
    printed constant, ``model.printed``); each end is checked to be a valid parameter value."""
    out: list[ParamRange] = []
    seen: set[str] = set()
    for key, lo, hi in specs:
        if key in seen:
            raise ParameterError(f"param {key}: given twice")
        seen.add(key)
        nominal = value_of(system, key)
        if nominal is None:  # an optional field the model leaves unset: no law reads it
            raise ParameterError(
                f"param {key}: the {model} model leaves it unset, so no output depends on it "
                "(set it with --set, or choose another model)"
            )
        if lo is None:
            lo, hi, source = printed_interval(model, key, nominal)
            if hi <= lo:
                raise ParameterError(
                    f"param {key}: its value {nominal:g} has no printed digits to round (give a range, {key}=LO:HI)"
                )
        else:
            source = "given"
        assert hi is not None  # parse_param gives both ends or neither
        for end in (lo, hi):
            try:
                with_values(system, {key: end})
            except ParameterError as exc:
                raise ParameterError(f"param {key}: {end:g} is not a valid value ({exc})") from None
        out.append(ParamRange(key, nominal, float(lo), float(hi), source))
    if not out:
        raise ParameterError("param: no parameters to vary")
    return out


# --- the analysis --------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class ParamEffect:
    """What one parameter does to the output: the one-at-a-time values at the ends of its
    interval and their span (output units) and share of the box's range; the local derivative
    dy/dp (output units per parameter unit) with its error estimate, the elasticity
    d ln y/d ln p and the change over one half-width; the Sobol' first-order and total indices
    (shares of the output's variance) with the half-widths of their confidence intervals, and
    Morris mu* (with its half-width) and sigma (output units per full interval); None where
    the global indices were not computed (``Sensitivity.global_note`` says why)."""

    name: str
    nominal: float
    lo: float
    hi: float
    source: str
    y_lo: float
    y_hi: float
    span: float
    share_of_range: float
    derivative: float
    derivative_error: float
    elasticity: float
    change_per_half_width: float
    s1: float | None = None
    s1_conf: float | None = None
    st: float | None = None
    st_conf: float | None = None
    mu_star: float | None = None
    mu_star_conf: float | None = None
    sigma: float | None = None

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(self.__dict__)


@dataclass(frozen=True, kw_only=True)
class Sensitivity:
    """The result: the output at the nominal point and its range over the box (with the
    parameter values of the extremes), the effect of each parameter, the dominant one (by the
    one-at-a-time span; beside it the largest total Sobol' index and the largest Morris mu*,
    None without them), how many evaluations of each kind were made (and how many gave no
    value), the base sample N of the global indices (0: none) and their confidence level, why
    a global index is missing (empty when none is), and the samples (corners and Saltelli's
    points with their values)."""

    output: str
    symbol: str
    unit: str
    nominal_value: float
    minimum: float
    maximum: float
    at_minimum: dict
    at_maximum: dict
    effects: tuple[ParamEffect, ...]
    dominant: str
    dominant_total: str | None
    dominant_morris: str | None
    n_corners: int
    n_base: int
    n_saltelli: int
    n_morris: int
    conf_level: float
    global_note: str
    n_evaluations: int
    n_failed: int
    samples: tuple[tuple[dict, float], ...]
    method: str
    paper: float | None
    paper_says: str
    seconds: float

    def as_dict(self) -> dict:
        """Plain dict for JSON (the samples as parameter dicts with the output under ``y``)."""
        d = {k: v for k, v in self.__dict__.items() if k not in ("effects", "samples")}
        d["effects"] = [e.as_dict() for e in self.effects]
        d["samples"] = [dict(p, y=y) for p, y in self.samples]
        return d


METHOD = (
    "range: min/max of the output at the nominal point, both ends of each interval (one at a time), "
    "{corners} and the points of the global indices; derivatives: central differences at "
    "steps h and h/2 (h = half-width) with Richardson extrapolation, error |D(h/2) - D(h)|/3; "
    "dominance: the one-at-a-time span as a share of the range; global indices (SALib, each parameter "
    "uniform and independent over its interval): {global_}"
)
GLOBAL = (
    "Sobol' first-order S1 and total ST on Saltelli's sampling, base N = {n} ({saltelli} points, scrambled "
    "Sobol' sequence, seed {seed}), {conf:g} % bootstrap intervals; Morris mu*, sigma from {n} trajectories "
    "on {levels} levels ({morris} points, seed {seed})"
)


def _key(point: dict[str, float]) -> tuple:
    return tuple(sorted((k, float(f"{v:.12g}")) for k, v in point.items()))


def sensitivity(
    system: ValveSystem,
    output: str | Output,
    ranges: list[ParamRange],
    samples: int = 16,
    seed: int = 0,
    settings: FlowSettings = FlowSettings(),
    progress: Callable[[int, int], None] | None = None,
) -> Sensitivity:
    """The sensitivity of ``output`` at ``system`` over the box ``ranges`` (module docstring),
    with ``samples`` the base N of the global indices (0 or a power of 2 >= 4; 0: none) and
    ``seed`` their seed (>= 0). ``progress(done, total)`` is called after each evaluation.
    ParameterError when the output has no value at the nominal point."""
    t0 = time.perf_counter()
    out = output if isinstance(output, Output) else output_named(output)
    if samples < 0:
        raise ParameterError(f"samples: must be >= 0, got {samples}")
    check_base_samples(samples)
    if seed < 0:
        raise ParameterError(f"seed: must be >= 0, got {seed}")
    names = [r.name for r in ranges]
    nominal = {r.name: r.nominal for r in ranges}
    d = len(ranges)
    corners = (
        [dict(zip(names, c)) for c in itertools.product(*[(r.lo, r.hi) for r in ranges])] if d <= MAX_CORNER_DIM else []
    )
    bounds = [(r.name, r.lo, r.hi) for r in ranges]
    x_sobol = sobol_points(bounds, samples, seed) if samples else np.empty((0, d))
    x_morris = morris_points(bounds, samples, seed) if samples else np.empty((0, d))
    saltelli = [dict(zip(names, map(float, row))) for row in x_sobol]
    morris = [dict(zip(names, map(float, row))) for row in x_morris]
    oat = {}
    for r in ranges:
        oat[r.name] = [dict(nominal, **{r.name: r.lo}), dict(nominal, **{r.name: r.hi})]
    steps = {
        r.name: [
            dict(nominal, **{r.name: r.nominal + s * h}) for h in (r.half_width, 0.5 * r.half_width) for s in (1, -1)
        ]
        for r in ranges
    }
    plan = (
        [nominal]
        + [p for ps in oat.values() for p in ps]
        + [p for ps in steps.values() for p in ps]
        + corners
        + saltelli
        + morris
    )
    total = len({_key(p) for p in plan})
    cache: dict[tuple, float] = {}
    hint: list[float | None] = [None]

    def y(point: dict[str, float]) -> float:
        k = _key(point)
        if k not in cache:
            try:
                cache[k] = float(out.compute(with_values(system, point), settings, hint[0]))
            except ParameterError:  # a derivative step beyond a parameter's valid values
                cache[k] = math.nan
            if progress is not None:
                progress(len(cache), total)
        return cache[k]

    y0 = y(nominal)
    if not math.isfinite(y0):
        raise ParameterError(f"output: {out.name} has no value at the nominal point ({out.meaning})")
    hint[0] = y0
    inside = [(nominal, y0)]
    effects_raw = []
    for r in ranges:
        ylo, yhi = y(oat[r.name][0]), y(oat[r.name][1])
        inside += [(oat[r.name][0], ylo), (oat[r.name][1], yhi)]
        yp1, ym1, yp2, ym2 = (y(p) for p in steps[r.name])
        h = r.half_width
        if h > 0 and all(math.isfinite(v) for v in (yp1, ym1, yp2, ym2)):
            d1, d2 = (yp1 - ym1) / (2 * h), (yp2 - ym2) / h
            deriv, err = (4 * d2 - d1) / 3, abs(d2 - d1) / 3
        else:
            deriv = err = math.nan
        effects_raw.append((r, ylo, yhi, deriv, err))
    sampled = [(p, y(p)) for p in corners + saltelli]
    y_morris = [y(p) for p in morris]
    inside += sampled + list(zip(morris, y_morris))
    good = [(p, v) for p, v in inside if math.isfinite(v)]
    ys = np.array([v for _, v in good])
    i_min, i_max = int(np.argmin(ys)), int(np.argmax(ys))
    y_range = float(ys[i_max] - ys[i_min])
    y_sobol = np.array([v for _, v in sampled[len(corners) :]])
    si, mi, note = _global_indices(bounds, samples, seed, x_sobol, y_sobol, x_morris, np.array(y_morris))
    effects = [_effect(i, raw, si, mi, y_range, y0) for i, raw in enumerate(effects_raw)]
    spans = [e.span if math.isfinite(e.span) else -1.0 for e in effects]
    dominant = effects[int(np.argmax(spans))].name
    n_failed = sum(1 for v in cache.values() if not math.isfinite(v))
    return Sensitivity(
        output=out.name,
        symbol=out.symbol,
        unit=out.unit,
        nominal_value=y0,
        minimum=float(ys[i_min]),
        maximum=float(ys[i_max]),
        at_minimum=good[i_min][0],
        at_maximum=good[i_max][0],
        effects=tuple(effects),
        dominant=dominant,
        dominant_total=None if si is None else names[int(np.argmax(si.st))],
        dominant_morris=None if mi is None else names[int(np.argmax(mi.mu_star))],
        n_corners=len(corners),
        n_base=samples,
        n_saltelli=len(saltelli),
        n_morris=len(morris),
        conf_level=CONF_LEVEL,
        global_note=note,
        n_evaluations=len(cache),
        n_failed=n_failed,
        samples=tuple(sampled),
        method=_method_text(len(corners), d, samples, len(saltelli), len(morris), seed),
        paper=out.paper,
        paper_says=out.paper_says,
        seconds=time.perf_counter() - t0,
    )


def _effect(i: int, raw: tuple, si: SobolIndices | None, mi: MorrisIndices | None, y_range: float, y0: float):
    """Parameter ``i``'s effect from its one-at-a-time values and derivative (``raw``), with its
    global indices where there are any; ``y_range`` the output's range over the box."""
    r, ylo, yhi, deriv, err = raw
    glob: dict[str, float] = {}
    if si is not None:
        glob.update(s1=si.s1[i], s1_conf=si.s1_conf[i], st=si.st[i], st_conf=si.st_conf[i])
    if mi is not None:
        glob.update(mu_star=mi.mu_star[i], mu_star_conf=mi.mu_star_conf[i], sigma=mi.sigma[i])
    span = abs(yhi - ylo) if math.isfinite(ylo) and math.isfinite(yhi) else math.nan
    return ParamEffect(
        name=r.name,
        nominal=r.nominal,
        lo=r.lo,
        hi=r.hi,
        source=r.source,
        y_lo=ylo,
        y_hi=yhi,
        span=span,
        share_of_range=span / y_range if y_range > 0 else math.nan,
        derivative=deriv,
        derivative_error=err,
        elasticity=deriv * r.nominal / y0 if r.nominal != 0 and y0 != 0 else math.nan,
        change_per_half_width=deriv * r.half_width,
        **glob,
    )


def _method_text(n_corners: int, d: int, samples: int, n_saltelli: int, n_morris: int, seed: int) -> str:
    """The method as the output states it: the corners sampled and the global designs."""
    corners_text = f"the {n_corners} corners of the box" if n_corners else f"no corners (d = {d} > {MAX_CORNER_DIM})"
    global_text = (
        GLOBAL.format(
            n=samples, saltelli=n_saltelli, morris=n_morris, seed=seed, conf=100 * CONF_LEVEL, levels=MORRIS_LEVELS
        )
        if samples
        else "none (base N = 0)"
    )
    return METHOD.format(corners=corners_text, global_=global_text)


def _global_indices(
    bounds, n: int, seed: int, x_sobol: np.ndarray, y_sobol: np.ndarray, x_morris: np.ndarray, y_morris: np.ndarray
) -> tuple[SobolIndices | None, MorrisIndices | None, str]:
    """The Sobol' and Morris indices from the values at their points, each None (with the
    reason, for the output) where a point gave no value or the output does not vary: SALib's
    estimators take neither a gap nor a constant."""
    if not n:
        return None, None, ""
    notes = []

    def usable(label: str, yv: np.ndarray) -> bool:
        bad = int(np.count_nonzero(~np.isfinite(yv)))
        if bad:
            notes.append(f"no {label}: {bad} of its {len(yv)} points without a value")
        elif np.ptp(yv) == 0:
            notes.append(f"no {label}: the output is the same at all its {len(yv)} points")
        return not bad and np.ptp(yv) > 0

    si = sobol_indices(bounds, y_sobol, seed) if usable("Sobol' indices", y_sobol) else None
    mi = morris_indices(bounds, x_morris, y_morris, seed) if usable("Morris indices", y_morris) else None
    return si, mi, "; ".join(notes)

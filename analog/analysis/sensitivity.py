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

import functools
import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analog.model.modes import REGULATION, folds
from analog.model.params import ParameterError, ValveParams, ValveSystem
from analog.model.printed import TABLES, printed_interval
from analog.model.vocabulary import canonical, value_of, with_values
from analog.analysis.bifurcation import cycle_fold, stable_cycle_exists
from analog.analysis.design import psi_cusp
from analog.analysis.equilibria import equilibria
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
from analog.analysis.inflow import stable_cycle
from analog.analysis.sensitivity_points import OUTPUT_POINTS
from analog.analysis.stability import regulation_damping
from analog.analysis.trajectory import FlowSettings

#: corners of the box are sampled up to this many parameters (2^7 = 128 evaluations)
MAX_CORNER_DIM = 7


def parameter_field(name: str) -> str:
    """The canonical name of a parameter (``model.vocabulary``, the one resolver)."""
    return canonical(name)


# --- the outputs ---------------------------------------------------------------------------


def _b_min(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    try:
        b = regulation_damping(system).b_min
    except ParameterError:  # no open equilibrium at this Q_in
        return math.nan
    return b if math.isfinite(b) else math.nan


#: psi (1/mm) so small that c_v is linear in x over the dome's travel: coexistence there means
#: it holds for every psi, and psi_cusp is reported as 0 (the folds never merge)
PSI_FLOOR = 1e-6


def cusp_of(valve: ValveParams, refit=None) -> float:
    """psi_cusp (1/mm) of ``design.psi_cusp`` to 1e-9 relative; 0 when regulation and fully
    open coexist down to PSI_FLOOR (no cusp), NaN when they do not coexist even at 100 /mm."""
    low = valve.with_overrides(psi_per_mm=PSI_FLOOR)
    if folds(refit(low) if refit else low).coexistence:
        return 0.0
    try:  # tight: the derivatives difference values a few per cent apart
        return psi_cusp(valve, refit, lo=PSI_FLOOR, hi=100.0, rel_tol=1e-9)
    except ValueError:  # no coexistence even at 100 /mm
        return math.nan


def _psi_cusp(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return cusp_of(system.valve)


@functools.lru_cache(maxsize=1)
def _example_refit():
    from analog.analysis.fitting import EXAMPLE_CSV, load_csv, refit_for

    return refit_for(load_csv(EXAMPLE_CSV))


def _psi_cusp_refit(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return cusp_of(system.valve, _example_refit())


def _fold(attr: str):
    def compute(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
        v = getattr(folds(system.valve), attr)
        return math.nan if v is None else float(v)

    return compute


def _dp_regulation(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return next((e.dp_kpa for e in equilibria(system) if e.branch == REGULATION), math.nan)


def _period(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    c = stable_cycle(system, settings)
    return math.nan if c is None else float(c.period_s)


def lpc_damping(
    system: ValveSystem, settings: FlowSettings = FlowSettings(), guess: float | None = None, rel_tol: float = 1e-5
) -> float:
    """The damping b (N s/mm) above which the stable cycle is gone (the fold of limit cycles of
    Fig. 14): ``bifurcation.cycle_fold`` on a bracket around ``guess`` (x/ 1.2, widened), or
    from a scan of b = 1..1e5 without one; NaN when no such b is found."""

    def exists(b: float) -> bool:
        return stable_cycle_exists(with_values(system, {"damping": b}), settings)

    if guess is None or not math.isfinite(guess):
        bs = np.geomspace(1.0, 1e5, 16)
        flags = [exists(float(b)) for b in bs]
        i = next((k for k in range(len(bs) - 1) if flags[k] and not flags[k + 1]), None)
        if i is None:
            return math.nan
        lo, hi = float(bs[i]), float(bs[i + 1])
    else:
        lo, hi = guess / 1.2, guess * 1.2
        for _ in range(4):
            if exists(lo):
                break
            lo /= 1.5
        else:
            return math.nan
        for _ in range(4):
            if not exists(hi):
                break
            hi *= 1.5
        else:
            return math.nan
    return float(cycle_fold(system, "damping", lo, hi, settings, rel_tol))


def _lpc(system: ValveSystem, settings: FlowSettings, hint: float | None) -> float:
    return lpc_damping(system, settings, hint)


@dataclass(frozen=True)
class Output:
    """One output of the analysis: its symbol and unit, how it is computed (system, flow
    settings, the nominal value as a hint -> value), the operating point the paper gives it
    (used where the command line leaves it open), the parameters it does not depend on (left
    out of the default set), whether it costs integrations, and the paper's value if it has one."""

    name: str
    symbol: str
    unit: str
    meaning: str
    compute: Callable[[ValveSystem, FlowSettings, float | None], float]
    point: dict
    ignores: frozenset
    costly: bool = False
    paper: float | None = None
    paper_says: str = ""


_EQ19 = frozenset({"damping", "c0", "q_in_slpm"})  # the curve of Eq. 19 has no b, C0 or Q_in
OUTPUTS: dict[str, Output] = {
    o.name: o
    for o in (
        Output(
            "b_min",
            "b_min",
            "N s/mm",
            "minimum stabilising damping of the regulation equilibrium (Eq. 35)",
            _b_min,
            OUTPUT_POINTS["b_min"],
            frozenset({"damping"}),
            paper=1230.0,
            paper_says="1230 N s/mm at psi = 10, Q_in = 15 (Sec. 4.3)",
        ),
        Output(
            "psi_cusp",
            "psi_cusp",
            "1/mm",
            "psi below which regulation and fully open cannot coexist (Sec. 4.2; "
            "0 where they coexist at every psi), c_i and s_inf kept",
            _psi_cusp,
            OUTPUT_POINTS["psi_cusp"],
            _EQ19 | {"psi_per_mm"},
            paper=0.22,
            paper_says="psi_cusp ~ 0.22 /mm (Sec. 4.2, c_i and s_inf refitted per psi)",
        ),
        Output(
            "psi_cusp_refit",
            "psi_cusp",
            "1/mm",
            "psi_cusp with c_i and s_inf refitted at each psi to the "
            "example open-state data (the Fig. 3 power law), as the paper refits to its measurements",
            _psi_cusp_refit,
            OUTPUT_POINTS["psi_cusp_refit"],
            _EQ19 | {"psi_per_mm", "c_i", "s_inf"},
            paper=0.22,
            paper_says="psi_cusp ~ 0.22 /mm (Sec. 4.2, c_i and s_inf refitted per psi)",
        ),
        Output(
            "q_plus",
            "Q+_fold",
            "SLPM",
            "local maximum of Q_eq(x), end of regulation (Eq. 19)",
            _fold("q_plus_slpm"),
            OUTPUT_POINTS["q_plus"],
            _EQ19,
        ),
        Output(
            "q_minus",
            "Q-_fold",
            "SLPM",
            "local minimum of Q_eq(x), start of the fully open state (Eq. 19)",
            _fold("q_minus_slpm"),
            OUTPUT_POINTS["q_minus"],
            _EQ19,
            paper_says="the fully open state starts around Q_in ~ 18 SLPM (Sec. 4.1, initial model)",
        ),
        Output(
            "q_reg_minus",
            "Q-_reg",
            "SLPM",
            "lowest inflow with an open equilibrium (Eq. 38)",
            _fold("q_reg_minus_slpm"),
            OUTPUT_POINTS["q_reg_minus"],
            _EQ19,
        ),
        Output(
            "lpc",
            "b_LPC",
            "N s/mm",
            "damping at the fold of limit cycles (Fig. 14)",
            _lpc,
            OUTPUT_POINTS["lpc"],
            frozenset({"damping"}),
            costly=True,
            paper=220.0,
            paper_says="b ~ 220 N s/mm at Q_in = 15 (Sec. 5.2)",
        ),
        Output(
            "period",
            "T",
            "s",
            "period of the stable limit cycle (oscillation mode)",
            _period,
            OUTPUT_POINTS["period"],
            frozenset(),
            costly=True,
        ),
        Output(
            "dp_regulation",
            "dp_reg",
            "kPa",
            "pressure of the regulation equilibrium (Eq. 19)",
            _dp_regulation,
            OUTPUT_POINTS["dp_regulation"],
            frozenset({"damping", "c0"}),
            paper_says="regulation from ~25 kPa at low flow to ~40 kPa at high flow (Sec. 4)",
        ),
    )
}


def output_named(name: str) -> Output:
    """The Output called ``name``, or ParameterError listing the known ones."""
    try:
        return OUTPUTS[name]
    except KeyError:
        raise ParameterError(f"output: unknown output {name!r}; known: {sorted(OUTPUTS)}") from None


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
    out, seen = [], set()
    for key, lo, hi in specs:
        if key in seen:
            raise ParameterError(f"param {key}: given twice")
        seen.add(key)
        nominal = value_of(system, key)
        if lo is None:
            lo, hi, source = printed_interval(model, key, nominal)
            if hi <= lo:
                raise ParameterError(
                    f"param {key}: its value {nominal:g} has no printed digits to round (give a range, {key}=LO:HI)"
                )
        else:
            source = "given"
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
    effects = []
    for i, (r, ylo, yhi, deriv, err) in enumerate(effects_raw):
        glob = {}
        if si is not None:
            glob.update(s1=si.s1[i], s1_conf=si.s1_conf[i], st=si.st[i], st_conf=si.st_conf[i])
        if mi is not None:
            glob.update(mu_star=mi.mu_star[i], mu_star_conf=mi.mu_star_conf[i], sigma=mi.sigma[i])
        span = abs(yhi - ylo) if math.isfinite(ylo) and math.isfinite(yhi) else math.nan
        effects.append(
            ParamEffect(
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
        )
    spans = [e.span if math.isfinite(e.span) else -1.0 for e in effects]
    dominant = effects[int(np.argmax(spans))].name
    n_failed = sum(1 for v in cache.values() if not math.isfinite(v))
    corners_text = f"the {len(corners)} corners of the box" if corners else f"no corners (d = {d} > {MAX_CORNER_DIM})"
    global_text = (
        GLOBAL.format(
            n=samples,
            saltelli=len(saltelli),
            morris=len(morris),
            seed=seed,
            conf=100 * CONF_LEVEL,
            levels=MORRIS_LEVELS,
        )
        if samples
        else "none (base N = 0)"
    )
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
        method=METHOD.format(corners=corners_text, global_=global_text),
        paper=out.paper,
        paper_says=out.paper_says,
        seconds=time.perf_counter() - t0,
    )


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

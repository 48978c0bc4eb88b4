"""Fitting the conductance (and, for the modified model, the soft curve) to measured dp(Q_out)
(Secs. 4.2 and 5.1).

Data are quasi-static points (Q_out SLPM, dp kPa), each labelled ``open`` (fully open state)
or ``regulation``. The model's quasi-static curve is the equilibrium curve of Eq. 19,
x -> (c_v(x) sqrt(p_S(x)), p_S(x)); an ``open`` point is compared with the branch beyond the
open curve's pressure minimum, a ``regulation`` point with the branch from x_open to the Q+
fold.

* ``fit_open_conductance``: c_i and s_inf from open-state data. On the open branch p_S is
  monotone, so each point fixes its x = p_S^-1(dp) whatever the conductance, and
  Q = c_v(x) sqrt(dp) is linear in (c_i, s_inf): an exact linear least-squares problem.
* ``fit``: any set of valve fields (e.g. x_shift_mm, psi_per_mm, c_i, s_inf, k_s_soft,
  k_r_soft) by nonlinear least squares on the pressure residuals.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from analog.model import physics as ph
from analog.model.numeric import ValveFunctions
from analog.model.params import ParameterError, ValveParams
from analog.analysis.equilibria import spring_extrema

#: The example data set shipped with the package (generated, not measured: see its header).
EXAMPLE_CSV = Path(__file__).resolve().parent.parent / "data" / "open_state_power_law.csv"
MODES = ("open", "regulation")


@dataclass(frozen=True)
class PressureFlowData:
    """Quasi-static points: Q_out (SLPM), dp (kPa) and the mode of each point."""

    q_slpm: np.ndarray
    dp_kpa: np.ndarray
    mode: tuple[str, ...]
    source: str = ""

    def __post_init__(self) -> None:
        q, dp = np.asarray(self.q_slpm, float), np.asarray(self.dp_kpa, float)
        if q.shape != dp.shape or q.ndim != 1 or len(q) != len(self.mode):
            raise ParameterError("data: q_out_slpm, dp_kpa and mode must be equally long columns")
        if len(q) == 0 or not (np.all(np.isfinite(q)) and np.all(np.isfinite(dp))):
            raise ParameterError("data: need at least one finite (q_out_slpm, dp_kpa) point")
        if np.any(q <= 0) or np.any(dp <= 0):
            raise ParameterError("data: flows and pressures must be > 0")
        bad = sorted(set(self.mode) - set(MODES))
        if bad:
            raise ParameterError(f"data: unknown mode(s) {bad}; use {MODES}")
        object.__setattr__(self, "q_slpm", q)
        object.__setattr__(self, "dp_kpa", dp)

    def select(self, mode: str) -> PressureFlowData:
        """The points of one mode."""
        m = np.array([x == mode for x in self.mode])
        return PressureFlowData(self.q_slpm[m], self.dp_kpa[m], tuple(mode for _ in range(m.sum())), self.source)


def load_csv(path: str | Path) -> PressureFlowData:
    """Read a CSV with columns ``q_out_slpm``, ``dp_kpa`` and optionally ``mode`` (open or
    regulation, default open); lines starting with '#' are comments."""
    path = Path(path)
    try:
        numbered = [
            (i, ln)
            for i, ln in enumerate(path.read_text().splitlines(), 1)
            if ln.strip() and not ln.lstrip().startswith("#")
        ]
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"data: cannot read {path}: {getattr(exc, 'strerror', None) or exc}") from None
    rows = list(csv.DictReader(ln for _, ln in numbered))
    if not rows or not {"q_out_slpm", "dp_kpa"} <= set(rows[0]):
        raise ParameterError(f"data: {path} needs the columns q_out_slpm and dp_kpa")
    q: list[float] = []
    dp: list[float] = []
    mode: list[str] = []
    for (line, _), r in zip(numbered[1:], rows):  # the file's own line numbers, as an editor shows them
        for column, out in (("q_out_slpm", q), ("dp_kpa", dp)):
            text = r.get(column)
            try:
                value = float(text) if text is not None else math.nan  # None: a short row
            except (TypeError, ValueError):
                value = math.nan
            if not math.isfinite(value):
                raise ParameterError(
                    f"data: {path} line {line}, column {column}: expected a finite number, got {text!r}"
                )
            out.append(value)
        m = (r.get("mode") or "open").strip()
        if m not in ("open", "regulation"):
            raise ParameterError(f"data: {path} line {line}, column mode: expected open or regulation, got {m!r}")
        mode.append(m)
    return PressureFlowData(np.array(q), np.array(dp), tuple(mode), str(path))


def power_law_data(q_slpm: Sequence[float], a: float = 0.032, b: float = 1.68) -> PressureFlowData:
    """Open-state points on the paper's fitted law dp = a Q^b (Sec. 2, Fig. 3; kPa, SLPM)."""
    q = np.asarray(q_slpm, float)
    return PressureFlowData(q, a * q**b, tuple("open" for _ in q), f"dp = {a} Q^{b}")


def _curve(valve: ValveParams, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    fns = ValveFunctions(valve)
    p = fns.spring_pressure_kpa(x)
    return fns.flow_slpm(p, x), p


def branch_curves(valve: ValveParams, q_max_slpm: float, n: int = 3000) -> dict:
    """The two quasi-static branches as (Q SLPM, dp kPa) arrays with Q increasing:
    ``regulation`` from x_open to the first local maximum of Q (the Q+ fold) and ``open``
    from the open curve's pressure minimum until Q exceeds q_max_slpm."""
    x_min = spring_extrema(valve, ph.OPEN).x_min_mm
    eps = 1e-9 * max(1.0, abs(valve.x_open_mm))
    xr = np.linspace(valve.x_open_mm + eps, x_min, n)
    qr, pr = _curve(valve, xr)
    drop = np.flatnonzero(np.diff(qr) <= 0)
    end = drop[0] + 1 if len(drop) else len(qr)
    x_hi = x_min + valve.h0_mm
    for _ in range(12):  # extend the open branch until it covers the data
        xo = np.linspace(x_min, x_hi, n)
        qo, po = _curve(valve, xo)
        if qo[-1] >= q_max_slpm:
            break
        x_hi = x_min + 2 * (x_hi - x_min)
    return {"regulation": (qr[:end], pr[:end]), "open": (qo, po)}


def model_pressure(valve: ValveParams, data: PressureFlowData) -> np.ndarray:
    """The model's dp (kPa) at each data point's Q on that point's branch; a point outside
    the branch's flow range gets the branch end's pressure (so it still pulls the fit)."""
    curves = branch_curves(valve, float(data.q_slpm.max()) * 1.05)
    out = np.empty(len(data.q_slpm))
    for mode in MODES:
        m = np.array([x == mode for x in data.mode])
        if m.any():
            qc, pc = curves[mode]
            out[m] = np.interp(data.q_slpm[m], qc, pc)
    return out


@dataclass(frozen=True)
class FitResult:
    """Fitted valve, the fitted values by field name, the rms pressure residual (kPa), the
    number of points used and skipped (open points below the spring's pressure minimum cannot
    lie on the open branch)."""

    valve: ValveParams
    values: dict
    rms_kpa: float
    n_used: int
    n_skipped: int

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return {"values": self.values, "rms_kpa": self.rms_kpa, "n_used": self.n_used, "n_skipped": self.n_skipped}


def fit_open_conductance(valve: ValveParams, data: PressureFlowData) -> FitResult:
    """c_i (SLPM/sqrt kPa) and s_inf (SLPM/sqrt kPa/mm) from open-state points by linear
    least squares on Q (module docstring); rho and psi stay as given."""
    d = data.select("open")
    ex = spring_extrema(valve, ph.OPEN)
    use = d.dp_kpa > ex.p_min_kpa
    if use.sum() < 2:
        raise ParameterError(
            f"data: need >= 2 open-state points above the spring's minimum {ex.p_min_kpa:.3g} kPa, got {int(use.sum())}"
        )
    q, dp = d.q_slpm[use], d.dp_kpa[use]
    fns = ValveFunctions(valve)
    hi = ex.x_min_mm + valve.h0_mm
    while fns.spring_pressure_kpa(hi) < dp.max():
        hi = ex.x_min_mm + 2 * (hi - ex.x_min_mm)
    xs = np.linspace(ex.x_min_mm, hi, 20001)
    x = np.interp(dp, fns.spring_pressure_kpa(xs), xs)
    # Q = c_v(x) ssqrt(dp) is linear in (c_i, s_inf) (Eq. 37): its two columns are the flows
    # of the same law with (c_i, s_inf) = (1, 0) and the increment from (1, 0) to (1, 1).
    col_ci = ValveFunctions(valve.with_overrides(c_i=1.0, s_inf=0.0)).flow_slpm(dp, x)
    col_sinf = ValveFunctions(valve.with_overrides(c_i=1.0, s_inf=1.0)).flow_slpm(dp, x) - col_ci
    a = np.column_stack([col_ci, col_sinf])
    (c_i, s_inf), *_ = np.linalg.lstsq(a, q, rcond=None)
    fitted = valve.with_overrides(c_i=float(c_i), s_inf=float(max(s_inf, 0.0)))
    rms = float(np.sqrt(np.mean((model_pressure(fitted, PressureFlowData(q, dp, tuple("open" for _ in q))) - dp) ** 2)))
    return FitResult(fitted, {"c_i": fitted.c_i, "s_inf": fitted.s_inf}, rms, int(use.sum()), int((~use).sum()))


def fit(valve: ValveParams, data: PressureFlowData, names: Sequence[str] = ("c_i", "s_inf")) -> FitResult:
    """Least-squares fit of the named valve fields (positive values) to ``data`` on the
    pressure residuals of ``model_pressure``, starting from the valve's own values."""
    names = tuple(names)
    x0 = np.array([getattr(valve, n) for n in names], float)
    if np.any(~np.isfinite(x0)) or np.any(x0 <= 0):
        raise ParameterError(f"fit: start values of {names} must be > 0, got {x0.tolist()}")

    def make(logs) -> ValveParams:
        return valve.with_overrides(**{n: float(math.exp(v)) for n, v in zip(names, logs)})

    def residual(logs):
        try:
            return model_pressure(make(logs), data) - data.dp_kpa
        except ParameterError:
            return np.full(len(data.dp_kpa), 1e3)

    sol = least_squares(residual, np.log(x0), x_scale=1.0, xtol=1e-12, ftol=1e-12)
    fitted = make(sol.x)
    rms = float(np.sqrt(np.mean(residual(sol.x) ** 2)))
    return FitResult(fitted, {n: getattr(fitted, n) for n in names}, rms, len(data.dp_kpa), 0)


def refit_for(data: PressureFlowData) -> Callable[[ValveParams], ValveParams]:
    """A function that refits c_i and s_inf of a valve to ``data`` (for ``design.psi_cusp``,
    which, like the paper, refits the conductance at every trial psi)."""

    def refit(valve: ValveParams) -> ValveParams:
        return fit_open_conductance(valve, data).valve

    return refit

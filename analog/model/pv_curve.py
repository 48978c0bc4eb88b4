"""A measured pressure-volume curve of an actuator: the points, checked, and the gas it stores.

The curve is a table of (gauge pressure kPa, inner volume mL) points, from a CSV file with the
header ``pressure_kpa,volume_ml`` (lines starting with ``#`` are comments) or given inline.
Checks: at least two points, finite numbers, pressures strictly increasing and above -101.325 kPa
(vacuum), volumes > 0 and non-decreasing (an actuator does not shrink as it is inflated).

The air inside is an isothermal ideal gas at the standard temperature of SLPM (20 °C,
``model/air``), so the standard volume it stores at gauge pressure p is
n(p) = V(p) (p_atm + p) / p_atm standard litres, 60 n in SLPM s. The analogue's charge is n; its
capacitance is C(p) = dn/dp. A rigid volume V gives C = 60 V / p_atm (``air.isothermal_capacitance``):
101.325 mL is the paper's C0 = 0.06 SLPM s/kPa.

n is interpolated over p by a monotone cubic (``pchip``) through the measured n_i = n(p_i),
which increase strictly (p increases, V does not decrease), so C(p) is the derivative of one
piecewise cubic and stays > 0. The end slopes are held at or above the rigid capacitance of the
end volume, 60 V / p_atm, which the secants of n never fall below (the gas compresses even
where the volume is flat). Beyond the table n continues as the straight line of its end slope:
C(p) is the end value, constant, so a run that leaves the table keeps a positive capacitance.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from analog.model import air
from analog.model import pchip
from analog.model.params import ParameterError

#: the CSV header, in this order
COLUMNS = ("pressure_kpa", "volume_ml")
MIN_POINTS = 2
#: SLPM s per (mL at the atmosphere): 1 mL = 1e-3 standard litre = 60e-3 SLPM s
SLPM_S_PER_ML = 60e-3


def stored_slpm_s(p_kpa, volume_ml):
    """Standard volume of the air in a volume ``volume_ml`` (mL) at gauge pressure ``p_kpa``
    (kPa), SLPM s: isothermal ideal gas at the standard temperature."""
    return SLPM_S_PER_ML * np.asarray(volume_ml, float) * (air.P_ATM_KPA + np.asarray(p_kpa, float)) / air.P_ATM_KPA


def rigid_capacitance(volume_ml: float) -> float:
    """Capacitance of a rigid volume (mL), SLPM s/kPa: 60 V / p_atm (``air.isothermal_capacitance``)."""
    return SLPM_S_PER_ML * volume_ml / air.P_ATM_KPA


def read_csv(path: str | Path, where: str) -> tuple[tuple[float, float], ...]:
    """(p kPa, V mL) rows of a CSV file with the header ``pressure_kpa,volume_ml``; a
    ParameterError naming ``where``, the file and the row otherwise (numbers are checked by
    ``check_points``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a spreadsheet's "CSV UTF-8" starts with a BOM
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else type(exc).__name__
        raise ParameterError(f"{where}: cannot read the curve file {path}: {reason}") from None
    rows = [
        (n, r)
        for n, r in enumerate(csv.reader(text.splitlines()), start=1)
        if r and not r[0].lstrip().startswith("#") and any(c.strip() for c in r)
    ]
    if not rows:
        raise ParameterError(f"{where}: the curve file {path} is empty")
    (n, header), body = rows[0], rows[1:]
    if tuple(c.strip().lower() for c in header) != COLUMNS:
        raise ParameterError(
            f"{where}: {path} row {n}: expected the header {','.join(COLUMNS)}, got {','.join(header)}"
        )
    points, numbers = [], []
    for n, row in body:
        if len(row) != 2:
            raise ParameterError(f"{where}: {path} row {n}: expected 2 columns ({','.join(COLUMNS)}), got {len(row)}")
        try:
            points.append((float(row[0]), float(row[1])))
        except ValueError:
            raise ParameterError(f"{where}: {path} row {n}: {','.join(row)!r} is not two numbers") from None
        numbers.append(f"row {n}")
    return check_points(points, f"{where}: {path}", numbers)


def check_points(points, where: str, labels: Sequence[str] | None = None) -> tuple[tuple[float, float], ...]:
    """The points as a tuple of (p kPa, V mL) float pairs, checked (see the module docstring);
    a ParameterError naming ``where`` and the point otherwise (``labels[i]``, default
    ``point <i+1>``; a file's row numbers)."""
    if isinstance(points, (str, bytes)) or not isinstance(points, Sequence):
        raise ParameterError(
            f"{where}: expected a CSV file or a table [[p_kpa, v_ml], ...], got {type(points).__name__}"
        )
    label = (lambda i: labels[i]) if labels is not None else (lambda i: f"point {i + 1}")
    out = []
    for i, pt in enumerate(points):
        if isinstance(pt, (str, bytes)) or not isinstance(pt, Sequence) or len(pt) != 2:
            raise ParameterError(f"{where}: {label(i)}: expected [p_kpa, v_ml], got {pt!r}")
        try:
            p, v = float(pt[0]), float(pt[1])
        except (TypeError, ValueError):
            raise ParameterError(f"{where}: {label(i)}: expected two numbers, got {pt!r}") from None
        if isinstance(pt[0], bool) or isinstance(pt[1], bool) or not (math.isfinite(p) and math.isfinite(v)):
            raise ParameterError(f"{where}: {label(i)}: expected two finite numbers, got {pt!r}")
        out.append((p, v))
    if len(out) < MIN_POINTS:
        raise ParameterError(f"{where}: a curve needs at least {MIN_POINTS} points, got {len(out)}")
    for i, ((p0, v0), (p1, v1)) in enumerate(zip(out, out[1:]), start=1):
        if not p1 > p0:
            raise ParameterError(f"{where}: {label(i)}: pressures must increase strictly, got {p1:g} after {p0:g} kPa")
        if v1 < v0:
            raise ParameterError(f"{where}: {label(i)}: volumes must not decrease, got {v1:g} after {v0:g} mL")
    if not out[0][0] > -air.P_ATM_KPA:
        raise ParameterError(
            f"{where}: {label(0)}: a gauge pressure must be above vacuum ({-air.P_ATM_KPA:g} kPa), got {out[0][0]:g}"
        )
    if not out[0][1] > 0:
        raise ParameterError(f"{where}: {label(0)}: volumes must be > 0 mL, got {out[0][1]:g}")
    return tuple(out)


def stored_pieces(points: Sequence[tuple[float, float]]) -> pchip.Pieces:
    """The monotone cubic of the stored standard volume n (SLPM s) over p (kPa) through the
    checked points; its slope is C(p), SLPM s/kPa (see the module docstring)."""
    p = np.array([pt[0] for pt in points])
    v = np.array([pt[1] for pt in points])
    floor = (rigid_capacitance(v[0]), rigid_capacitance(v[-1]))
    return pchip.pieces(p, stored_slpm_s(p, v), floor)


def volume_ml(pieces: pchip.Pieces, p_kpa) -> np.ndarray:
    """The interpolated inner volume (mL) at gauge pressure ``p_kpa``: n(p) p_atm / (p_atm + p)."""
    p = np.asarray(p_kpa, float)
    return pieces.value(p) * air.P_ATM_KPA / ((air.P_ATM_KPA + p) * SLPM_S_PER_ML)

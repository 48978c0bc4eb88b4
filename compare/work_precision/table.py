"""The study's tables as CSV text: one row per case and configuration (``COLUMNS``), the
preset check and the Pareto fronts; and the main table read back into rows."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ..errors import METRICS


#: CSV columns, in order.
COLUMNS = (
    "case",
    "backend",
    "family",
    "tol",
    "label",
    "status",
    "repeats",
    "wall_s",
    "wall_min_s",
    "wall_max_s",
    "analysis_s",
    "load_s",
    "run_s",
    "fetch_s",
    "pyspice_over_analysis",
    "wall_over_analysis",
    "steps",
    "rejected",
    "nfev",
    "err_headline",
    *(f"err_{m}" for m in METRICS),
    "settings",
    "message",
)


def to_csv(rows: list[dict]) -> str:
    """The table as CSV text (floats in repr, missing as empty)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        cells = []
        for c in COLUMNS:
            v = r.get(c)
            cells.append(
                ""
                if v is None or (isinstance(v, float) and math.isnan(v))
                else (repr(v) if isinstance(v, float) else v)
            )
        w.writerow(cells)
    return buf.getvalue()


def to_csv_presets(presets: list[dict]) -> str:
    """The preset check as CSV."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = (
        "preset",
        "backend",
        "stated_error",
        "err_headline",
        "err_period",
        "err_peaks",
        "err_switching",
        "err_waveform",
        "wall_s",
        "repeats",
        "meets",
    )
    w.writerow(cols)
    for p in presets:
        w.writerow([repr(p[c]) if isinstance(p[c], float) else p[c] for c in cols])
    return buf.getvalue()


def pareto_csv(fr: dict) -> str:
    """The fronts as CSV: case, metric, back end set, rank, time, error, configuration."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("case", "metric", "backends", "rank", "wall_s", "error", "config"))
    for case, ms in fr.items():
        for m, bs in ms.items():
            for b, front in bs.items():
                for i, (t, e, label) in enumerate(front):
                    w.writerow((case, m, b, i, repr(t), repr(e), label))
    return buf.getvalue()


def read_rows(path: Path) -> list[dict]:
    """The rows of a study's main table (``work_precision.csv``) with the errors, ``wall_s`` (s)
    and ``tol`` as floats (an empty cell is NaN); the other columns stay text."""
    with open(path) as fh:
        rows = []
        for r in csv.DictReader(fh):
            for k, v in r.items():
                if k.startswith("err_") or k in ("wall_s", "tol"):
                    r[k] = float(v) if v not in ("", "inf") else (math.inf if v == "inf" else math.nan)
            rows.append(r)
    return rows

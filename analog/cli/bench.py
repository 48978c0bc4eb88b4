"""``analog bench``: the accuracy-versus-time study from the command line.

The study lives in ``compare/work_precision.py`` beside the package (it is a study of the
package, not part of it); ``analog bench`` runs it from a source checkout.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

#: The source checkout that holds ``compare/`` (the package is installed editable from it).
REPO_ROOT = Path(__file__).resolve().parents[2]


def _study_module():
    """``compare.work_precision``, from the checkout when ``compare`` is not importable."""
    try:
        return importlib.import_module("compare.work_precision")
    except ModuleNotFoundError as exc:
        if exc.name not in ("compare", "compare.work_precision") or not (REPO_ROOT / "compare").is_dir():
            raise
        sys.path.insert(0, str(REPO_ROOT))
        return importlib.import_module("compare.work_precision")


def _run(args) -> int:
    return _study_module().run(args)


def register(sub) -> None:
    """Add ``analog bench`` (the work-precision study, ``--quick`` for CI) to the parser."""
    p = sub.add_parser("bench", help="work-precision study: error against wall time, ngspice and scipy")
    p.add_argument("--quick", action="store_true",
                   help="subset for CI (< 3 min): oscillator case, TMAX = 10 ms and RK45/DOP853/LSODA curves")
    p.add_argument("--out", default=str(REPO_ROOT / "compare" / "results"),
                   help="folder for work_precision.csv/.png, pareto.csv, presets.csv, study.json")
    p.add_argument("--repeats", type=int, default=5, help="timed repeats per point after one warm-up (>= 5)")
    p.add_argument("--recheck-targets", action="store_true",
                   help="only re-time the targets (interleaved head-to-head, scaling) from the table in --out")
    p.set_defaults(func=_run)

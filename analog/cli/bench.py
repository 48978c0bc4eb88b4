"""``analog bench``: the accuracy-versus-time study from the command line.

The study lives in the ``compare`` package beside ``analog`` (a study of the package, not part
of it); both are installed, so ``analog bench`` runs from an installed copy as from a checkout.
Its outputs go to ``runs/bench`` unless ``--out`` says otherwise (the committed results in
``compare/results/`` were written with ``--out compare/results``).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from analog.cli.commands import command_help

#: Default output folder, relative to the working directory (never the committed results).
DEFAULT_OUT = Path("runs") / "bench"


def _study_module():
    """``compare.work_precision.cli``, the study's command line (installed beside ``analog``)."""
    return importlib.import_module("compare.work_precision.cli")


def _run(args) -> int:
    return _study_module().run(args)


def register(sub) -> None:
    """Add ``analog bench`` (the work-precision study, ``--quick`` for CI) to the parser."""
    p = sub.add_parser("bench", help=command_help("bench"))
    p.add_argument(
        "--quick",
        action="store_true",
        help="subset for CI (< 3 min): oscillator case, TMAX = 10 ms and RK45/DOP853/LSODA curves; "
        "its files end in _quick (work_precision_quick.csv/.png, pareto_quick.csv, "
        "presets_quick.csv, study_quick.json), beside a full study's",
    )
    p.add_argument(
        "--out",
        default=str(DEFAULT_OUT),
        help="folder for work_precision.csv/.png, pareto.csv, presets.csv, study.json (with "
        f"--quick: the _quick names) (default {DEFAULT_OUT})",
    )
    p.add_argument("--repeats", type=int, default=5, help="timed repeats per point after one warm-up (>= 5)")
    p.add_argument(
        "--recheck-targets",
        action="store_true",
        help="only re-time the targets (interleaved head-to-head, scaling) from the table in --out",
    )
    p.set_defaults(func=_run)

"""The study's command line: ``python -m compare.work_precision`` and ``analog bench`` (which
shares ``add_arguments`` and ``run``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .measure import REPEATS
from .study import recheck_targets, study

#: the committed results, compare/results (beside this package)
DEFAULT_OUT = Path(__file__).resolve().parent.parent / "results"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The study's command-line options (shared by ``python -m`` and ``analog bench``)."""
    p.add_argument(
        "--quick",
        action="store_true",
        help="subset for CI (< 3 min): oscillator case, TMAX = 10 ms and RK45/DOP853/LSODA curves",
    )
    p.add_argument("--out", default=str(DEFAULT_OUT), help="folder for the CSV, PNG and JSON outputs")
    p.add_argument("--repeats", type=int, default=REPEATS, help="timed repeats per point after one warm-up (>= 5)")
    p.add_argument(
        "--recheck-targets",
        action="store_true",
        help="only re-time the targets (interleaved head-to-head, scaling) from the table in --out",
    )


def run(args) -> int:
    """Run the study from parsed arguments; exit status 1 when a check fails."""
    if args.repeats < 5:
        print("analog bench: --repeats must be at least 5 (the median of fewer is not a timing)", file=sys.stderr)
        return 2
    if getattr(args, "recheck_targets", False):
        out = recheck_targets(Path(args.out), args.repeats)
        h = out["head_to_head"]
        print(f"interleaved pairs ({h['pairs']}): {h['b']} takes {h['ratio_b_over_a']:.2f}x the time of {h['a']}")
        for sc in out["scaling"]:
            print(
                f"  {sc['backend']:5s} {sc['duration_s']:6g} s simulated: median {sc['wall_s']:.3f} s, "
                f"{1e3 * sc['wall_per_sim_s']:.2f} ms per simulated s"
            )
        return 0
    summary = study(args.quick, Path(args.out), args.repeats)
    t = summary["targets"]
    print(
        f"fronts monotone: {summary['fronts_monotone']}; presets meet stated error: "
        f"{summary['presets_meet_stated_error']}"
    )
    for p in summary["presets"]:
        print(
            f"  preset {p['preset']:9s} {p['backend']:5s} stated <= {p['stated_error']:.0e}  measured "
            f"{p['err_headline']:.2e}  median {p['wall_s']:.4f} s  {'ok' if p['meets'] else 'MISSES'}"
        )
    print(
        f"PySpice load+run+fetch / ngspice analysis time: median {t['pyspice_over_analysis_median']:.3f}, "
        f"max {t['pyspice_over_analysis_max']:.3f}"
    )
    if "speedup_balanced_vs_fastest_scipy" in t:
        print(
            f"balanced spice ({t['balanced_spice_error']:.2e}) vs fastest scipy at that error "
            f"({t['fastest_scipy_at_that_error']}): {t['speedup_balanced_vs_fastest_scipy']:.2f}x"
        )
    h = summary.get("head_to_head")
    if h:
        print(
            f"interleaved pairs: {h['b']} ({h['scipy_error']:.2e}) takes {h['ratio_b_over_a']:.2f}x the time of "
            f"the balanced ngspice preset ({h['spice_error']:.2e})"
        )
    print(f"study took {summary['study_wall_s']:.0f} s; outputs in {args.out}")
    return 0 if summary["fronts_monotone"] and summary["presets_meet_stated_error"] else 1


def main(argv: list[str] | None = None) -> int:
    """``python -m compare.work_precision``."""
    package = sys.modules[__package__]  # compare.work_precision: its docstring's first line describes the study
    p = argparse.ArgumentParser(
        prog="python -m compare.work_precision", description=(package.__doc__ or "").splitlines()[0]
    )
    add_arguments(p)
    return run(p.parse_args(argv))

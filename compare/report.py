"""Markdown tables of a finished work-precision study, for docs/accuracy.md.

    python -m compare.report [compare/results]

Reads ``work_precision.csv`` and ``study.json`` from the folder and prints: the cheapest
configuration of each back end at a ladder of error levels per case (where ngspice is faster
than scipy at equal accuracy and where it is not), the Pareto front of the oscillator, the
presets, the targets and the scaling with simulated time. Nothing here is typed in by hand.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

LEVELS = (1e-1, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6, 1e-8)


def _f(text) -> float:
    if text in (None, "", "inf"):
        return math.inf if text == "inf" else math.nan
    return float(text)


def load(folder: Path) -> tuple[list[dict], dict]:
    """(CSV rows, study summary) of a study folder. Adds the derived column
    ``err_period_maxima``: the worst of the period and the peak (maxima only) errors, the
    looser reading of the study's "period and peaks" target (the headline also counts troughs)."""
    with open(folder / "work_precision.csv") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        vals = [_f(r["err_period"]), _f(r["err_peak"])]
        real = [v for v in vals if not math.isnan(v)]
        r["err_period_maxima"] = repr(max(real)) if real else ""
    return rows, json.loads((folder / "study.json").read_text())


def level_table(rows: list[dict], case: str, metric: str = "headline") -> str:
    """Cheapest point of each back end per error level, and the time ratios scipy/ngspice and
    scipy/compiled."""
    out = [
        "| error <= | cheapest ngspice | time [s] | error | cheapest scipy | time [s] | error | "
        "cheapest compiled | time [s] | error | scipy / ngspice | scipy / compiled |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    sel = [r for r in rows if r["case"] == case and r["status"] == "ok" and "eps=" not in r["family"]]
    backends = ("spice", "scipy", "compiled")
    for level in LEVELS:
        best = {}
        for b in backends:
            ok = [r for r in sel if r["backend"] == b and _f(r[f"err_{metric}"]) <= level]
            best[b] = min(ok, key=lambda r: _f(r["wall_s"])) if ok else None
        cells = [f"{level:.0e}"]
        for b in backends:
            r = best[b]
            cells += (
                [r["label"], f"{_f(r['wall_s']):.4f}", f"{_f(r[f'err_{metric}']):.1e}"]
                if r
                else ["not reached", "", ""]
            )
        for other in ("spice", "compiled"):
            scipy_best, other_best = best["scipy"], best[other]
            cells.append(
                f"{_f(scipy_best['wall_s']) / _f(other_best['wall_s']):.2f}" if other_best and scipy_best else ""
            )
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def front_table(summary: dict, case: str, metric: str = "headline") -> str:
    """The Pareto front over both back ends."""
    out = ["| rank | configuration | median time [s] | error |", "|---|---|---|---|"]
    for i, (t, e, label) in enumerate(summary["fronts"][case][metric]["all"]):
        out.append(f"| {i} | {label} | {t:.3f} | {e:.2e} |")
    return "\n".join(out)


def presets_table(summary: dict) -> str:
    """Presets as re-measured by the study."""
    out = [
        "| preset | back end | stated error | measured error | period error | peaks error | median time [s] | meets |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in summary["presets"]:
        out.append(
            f"| {p['preset']} | {p['backend']} | {p['stated_error']:.0e} | {p['err_headline']:.2e} | "
            f"{p['err_period']:.2e} | {p['err_peaks']:.2e} | {p['wall_s']:.3f} | {p['meets']} |"
        )
    return "\n".join(out)


def scaling_table(summary: dict) -> str:
    """Median time against simulated time."""
    out = ["| back end | simulated [s] | median wall [s] | wall per simulated second [ms/s] |", "|---|---|---|---|"]
    for s in summary.get("scaling", []):
        out.append(f"| {s['backend']} | {s['duration_s']:g} | {s['wall_s']:.3f} | {1e3 * s['wall_per_sim_s']:.2f} |")
    return "\n".join(out)


def reference_table(summary: dict) -> str:
    """Reference method and the largest feature change when its rtol is halved."""
    out = ["| case | reference | largest relative change of a feature when rtol is halved |", "|---|---|---|"]
    for name, r in summary["reference"].items():
        conv = r.get("convergence_halving_rtol") or {}
        worst = max((v for v in conv.values() if v is not None), default=float("nan"))
        out.append(f"| {name} | {r['method']} rtol {r['rtol']:g} | {worst:.1e} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Print every table."""
    folder = Path((argv or sys.argv[1:] or [str(Path(__file__).resolve().parent / "results")])[0])
    rows, summary = load(folder)
    for case in sorted({r["case"] for r in rows}):
        metric = "headline"
        print(f"\n### {case}: cheapest configuration per error level ({metric})\n")
        print(level_table(rows, case, metric))
    for case in ("oscillator", "coexistence-oscillation"):
        print(f"\n### {case}: cheapest per error level, period and peak maxima only (troughs left out)\n")
        print(level_table(rows, case, "period_maxima"))
    print("\n### Pareto front, oscillator (worst of period and peaks)\n")
    print(front_table(summary, "oscillator"))
    print("\n### Presets\n")
    print(presets_table(summary))
    print("\n### References\n")
    print(reference_table(summary))
    print("\n### Scaling\n")
    print(scaling_table(summary))
    print("\n### Targets\n")
    print("```\n" + json.dumps(summary["targets"], indent=1) + "\n```")
    return 0


if __name__ == "__main__":
    sys.exit(main())

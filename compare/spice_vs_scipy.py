"""ngspice against scipy on the paper's single-valve cases: the figures quoted in docs/accuracy.md.

    python compare/spice_vs_scipy.py [--repeats 5] [--csv FILE] [--figure FILE.png]

Cases: the initial model oscillating (Q_in = 4 SLPM, b = 20 N s/mm) and the modified model at
Q_in = 15, b = 20 from the closed start (oscillation) and from beside the equilibrium
(regulation): the coexistence the paper is about. Both back ends at their default settings
(ngspice gear, RELTOL 1e-6, TMAX 1 ms; scipy LSODA rtol 1e-8), 30 s, metrics over the last half.
Wall times are medians of ``--repeats`` runs after one warm-up, and their ratio is taken in the
same process, because the machine is shared.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path
from typing import Any

from analog.results.metrics import compute_metrics
from analog.model.params import ValveSystem, preset
from analog.backends.simulate import simulate_valve
from analog.scenes.single_valve import start_state

CASES = [
    ("initial Q=4 b=20, closed start", "initial", 4.0, "closed"),
    ("modified Q=15 b=20, closed start", "modified", 15.0, "closed"),
    ("modified Q=15 b=20, equilibrium start", "modified", 15.0, "equilibrium"),
]
DURATION_S = 30.0


def _rel(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else abs(a - b) / abs(b)


def _abs(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else abs(a - b)


def run_case(model: str, q_in: float, start: str, repeats: int) -> dict:
    """Both back ends on one case; the metrics of the last run and median wall times (s)."""
    system = ValveSystem(preset(model, damping=20.0), q_in)
    x0 = start_state(system, start)
    out = {}
    for backend in ("spice", "scipy"):
        simulate_valve(system, x0, DURATION_S, backend).raise_for_status()  # warm-up
        walls, result = [], None
        for _ in range(repeats):
            result = simulate_valve(system, x0, DURATION_S, backend).raise_for_status()
            walls.append(result.wall_s)
        assert result is not None  # --repeats is at least 1
        out[backend] = (compute_metrics(result, system.valve).as_dict(), statistics.median(walls), result)
    sp, sc = out["spice"][0], out["scipy"][0]
    return {
        "_results": (out["spice"][2], out["scipy"][2]),
        "mode_spice": sp["mode"],
        "mode_scipy": sc["mode"],
        "period_spice_s": sp["period_s"],
        "period_scipy_s": sc["period_s"],
        "period_rel_diff": _rel(sp["period_s"], sc["period_s"]),
        "dp_max_rel_diff": _rel(sp["dp_max_kpa"], sc["dp_max_kpa"]),
        "dp_min_abs_diff_kpa": _abs(sp["dp_min_kpa"], sc["dp_min_kpa"]),
        "dp_final_abs_diff_kpa": _abs(sp["dp_final_kpa"], sc["dp_final_kpa"]) if sp["mode"] != "oscillation" else None,
        "x_final_abs_diff_mm": _abs(sp["x_final_mm"], sc["x_final_mm"]) if sp["mode"] != "oscillation" else None,
        "wall_spice_median_s": out["spice"][1],
        "wall_scipy_median_s": out["scipy"][1],
        "wall_ratio_spice_over_scipy": out["spice"][1] / out["scipy"][1],
        "steps_spice": out["spice"][2].stats.get("steps"),
        "steps_scipy": out["scipy"][2].stats.get("steps"),
    }


def write_figure(path: Path, rows: list[dict]) -> None:
    """Delta p(t) over the last 5 s of each case, ngspice and scipy overlaid."""
    from analog.results.plots import pyplot

    plt = pyplot()

    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.4 * len(rows)), sharey=True, constrained_layout=True)
    for ax, row in zip(axes, rows):
        styles: tuple[dict[str, Any], ...] = ({"lw": 1.8}, {"lw": 1.0, "ls": "--"})
        for r, style in zip(row["_results"], styles):
            m = r.t_s >= DURATION_S - 5
            ax.plot(r.t_s[m], r.dp_kpa[m], label=r.backend, **style)
        ax.set_title(f"{row['case']}: {row['mode_spice']} (spice) / {row['mode_scipy']} (scipy)", fontsize=10)
        ax.set_ylabel("Δp [kPa]")
        ax.set_ylim(0, 85)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("t [s]")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main(argv: list[str] | None = None) -> int:
    """Print the comparison table (Markdown) and optionally write it as CSV."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per back end and case (median)")
    ap.add_argument("--csv", default=None, help="also write the table to this CSV file")
    ap.add_argument("--figure", default=None, help="also plot Delta p(t) of every case, both back ends, to this PNG")
    args = ap.parse_args(argv)
    rows = [{"case": name, **run_case(model, q, start, args.repeats)} for name, model, q, start in CASES]
    if args.figure:
        write_figure(Path(args.figure), rows)
    cols = [c for c in rows[0] if not c.startswith("_")]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    if args.csv:
        Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    agree = all(r["mode_spice"] == r["mode_scipy"] for r in rows)
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())

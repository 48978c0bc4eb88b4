"""Throughput of the 441-point mode map of the modified model with the compiled back end, and its
modes against the committed ngspice maps (docs/sweeps/modified-{closed,equilibrium}/points.csv).

The map: damping 2..2000 N s/mm (21, log) x Q_in 1..40 SLPM (21), 30 s runs, from the closed
start and from beside the regulation equilibrium, as in docs/sweeps/. Measured two ways:

- in process: ``run_sweep`` on a warm process (compiled code loaded from the cache), the table
  written as the CLI writes it; median over ``--repeats`` runs, each start in turn;
- a fresh process: ``analog sweep ... --backend compiled`` timed from the outside, so Python's
  start, the imports and the cache load are in the figure; so is the 10 000-point map (100 x 100
  over the same ranges).

    python3 docs/benchmarks/mode_map.py --repeats 3 --rtol 1e-4
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
GRID = {"damping": list(np.geomspace(2.0, 2000.0, 21)), "q_in_slpm": list(np.linspace(1.0, 40.0, 21))}
CLI_GRID = ["--grid", "damping=2:2000:21:log", "--grid", "qin=1:40:21"]
LARGE_GRID = ["--grid", "damping=2:2000:100:log", "--grid", "qin=1:40:100"]  # 10 000 points


#: a fresh process timing its own phases before the first point of a map: numpy, the CLI's
#: module, numba, then a one-point compiled sweep (which loads the cached machine code of the
#: batch kernel); and whether sympy and scipy's solvers were loaded by then (a map of a case
#: whose layout and mode bounds are kept needs neither)
FRESH_PHASES = """
import json, sys, time
t0 = time.perf_counter()
import numpy
t1 = time.perf_counter()
import analog.cli.main
t2 = time.perf_counter()
import numba
t3 = time.perf_counter()
from analog.backends.settings import CompiledSettings
from analog.studies.sweep import SingleValveCase, run_sweep
case = SingleValveCase(model="modified", start="{start}", duration_s=30.0, backend="compiled",
                       settings={{"compiled": CompiledSettings(rtol={rtol}, atol={rtol} * 1e-2)}})
run_sweep(case, {{"damping": [20.0], "q_in_slpm": [15.0]}}, progress=False)
t4 = time.perf_counter()
print(json.dumps({{"numpy": t1 - t0, "analog_cli": t2 - t1, "numba": t3 - t2,
                  "first_point_with_cache_load": t4 - t3, "sympy_loaded": "sympy" in sys.modules,
                  "scipy_optimize_loaded": "scipy.optimize" in sys.modules}}))
"""


def _modes(path: Path) -> dict:
    with open(path) as fh:
        return {(round(float(r["damping"]), 9), round(float(r["q_in_slpm"]), 9)): r["mode"] for r in csv.DictReader(fh)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rtol", type=float, default=1e-4)
    ap.add_argument("--out-json", default=str(HERE / "mode_map.json"))
    ap.add_argument("--out-md", default=str(HERE / "mode_map.md"))
    args = ap.parse_args(argv)
    from analog.backends.settings import CompiledSettings
    from analog.studies.sweep import SingleValveCase, run_sweep
    settings = CompiledSettings(rtol=args.rtol, atol=args.rtol * 1e-2)
    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rtol": args.rtol, "repeats": args.repeats,
              "command": "python3 docs/benchmarks/mode_map.py " + " ".join(argv or sys.argv[1:]), "starts": {}}
    for start in ("closed", "equilibrium"):
        case = SingleValveCase(model="modified", start=start, duration_s=30.0, backend="compiled",
                               settings={"compiled": settings})
        run_sweep(case, {"damping": [20.0], "q_in_slpm": [15.0]}, progress=False)   # loads the compiled code
        walls, rows = [], None
        for k in range(args.repeats):
            # each repeat's inflows moved by k micro-SLPM: the equilibria's positions are kept per
            # valve and Q_in in the process, and a repeat of the same grid would find them all
            # there, which no user's first map does; the modes are compared on the grid itself
            grid = {**GRID, "q_in_slpm": [q + 1e-6 * k for q in GRID["q_in_slpm"]]}
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                res = run_sweep(case, grid, out=Path(tmp) / "map", progress=False)
                walls.append(time.perf_counter() - t0)
                rows = res.rows if k == 0 else rows
        ref = _modes(ROOT / "docs" / "sweeps" / f"modified-{start}" / "points.csv")
        got = {(round(r["damping"], 9), round(r["q_in_slpm"], 9)): r["mode"] for r in rows}
        diffs = sorted((k, ref.get(k), got.get(k)) for k in ref if ref.get(k) != got.get(k))
        head = ["sweep", "--model", "modified", "--start", start, "--duration", "30"]
        tail = ["--backend", "compiled", "--rtol", f"{args.rtol:g}", "--atol", f"{args.rtol * 1e-2:g}"]
        cli = ["analog", *head, *CLI_GRID, *tail]
        large = []  # the 10 000-point map (100 x 100 over the same ranges), a fresh process each
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "analog.cli.main", *head, *LARGE_GRID, *tail,
                                "--out", str(Path(tmp) / "m")], check=True, capture_output=True, text=True)
                large.append(time.perf_counter() - t0)
        fresh = []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "analog.cli.main", *cli[1:], "--out", str(Path(tmp) / "m")],
                               check=True, capture_output=True, text=True)
                fresh.append(time.perf_counter() - t0)
        n = len(rows)
        phases = json.loads(subprocess.run([sys.executable, "-c", FRESH_PHASES.format(start=start, rtol=args.rtol)],
                                           check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1])
        report["starts"][start] = {
            "steps_total": int(sum(r["steps"] for r in rows)), "fresh_process_phases_s": phases,
            "points": n, "statuses": {s: sum(1 for r in rows if r["status"] == s) for s in {r["status"] for r in rows}},
            "in_process_wall_s": walls, "in_process_points_per_s": n / statistics.median(walls),
            "fresh_process_wall_s": fresh, "fresh_process_points_per_s": n / statistics.median(fresh),
            "large_map_fresh_process_wall_s": large, "large_map_points_per_s": 10000 / statistics.median(large),
            "cli": " ".join(cli), "mode_differences_vs_ngspice_map": [[list(k), a, b] for k, a, b in diffs]}
        print(f"{start}: {n / statistics.median(walls):.0f} points/s in process, "
              f"{n / statistics.median(fresh):.0f} points/s in a fresh process; {len(diffs)} mode differences; "
              f"10 000 points in a fresh process: {10000 / statistics.median(large):.0f} points/s")
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# Mode map throughput, compiled back end", "",
             f"- Command: `{report['command']}`", f"- Date: {report['date']}; cores: {report['nproc']}; "
             f"compiled rtol {args.rtol:g}, atol {args.rtol * 1e-2:g}; {args.repeats} repeats, medians", "",
             "| start | points | steps (all points) | in process [points/s] | fresh process, CLI [points/s] | "
             "modes differing from the ngspice map | 10 000 points, fresh process, CLI [points/s] |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for start, r in report["starts"].items():
        lines.append(f"| {start} | {r['points']} | {r['steps_total']} | {r['in_process_points_per_s']:.0f} | "
                     f"{r['fresh_process_points_per_s']:.0f} | {len(r['mode_differences_vs_ngspice_map'])} | "
                     f"{r['large_map_points_per_s']:.0f} |")
    lines += ["", "A fresh process before its first point (s, one run each; the one-point sweep loads the cached "
              "machine code of the batch kernel):", "",
              "| start | numpy | analog CLI | numba | first point (cache load) | sympy loaded "
              "| scipy.optimize loaded |",
              "|---|---:|---:|---:|---:|---|---|"]
    for start, r in report["starts"].items():
        ph = r["fresh_process_phases_s"]
        lines.append(f"| {start} | {ph['numpy']:.2f} | {ph['analog_cli']:.2f} | {ph['numba']:.2f} | "
                     f"{ph['first_point_with_cache_load']:.2f} | {ph['sympy_loaded']} | "
                     f"{ph['scipy_optimize_loaded']} |")
    lines += ["", "CLI form of each map: `" + report["starts"]["closed"]["cli"] + " --out DIR`; the 10 000-point "
              "map: the same with `" + " ".join(LARGE_GRID) + "`. In process, each repeat's inflows are moved by "
              "k micro-SLPM so that none finds the equilibria of an earlier repeat kept in the process.",
              "", "The ngspice maps it is compared with were made with the default ngspice settings "
              "(`docs/sweeps/`, 441 points from each start)."]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out_json} and {args.out_md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

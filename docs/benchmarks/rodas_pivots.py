"""How often the Rosenbrock methods' LU of W = I / (h gamma) - J needs its row swaps: every LU of
the compiled kernel's Rodas4 and Rosenbrock 2(3) runs on the valve (both models, a grid of damping
and Q_in, closed start) and on the built-in multi-state scenes, counted.

The kernel is run from a copy of the package in a temporary folder whose ``kernel._lu`` prints,
for each factorisation, the smallest ratio over its columns of |diagonal| to the largest |entry
below it| at the time the column is eliminated (below 1: the column takes a row swap; 0: the
diagonal was exactly zero, a step an LU without pivoting cannot take) and, for each swap at a
column after the first, that column; its Rodas4 steps all run on arrays, through ``_lu`` (the
generated step gives the same numbers to the bit). The copy has its own compile cache (the integrators
compile once, about 100 CPU s). Whether the generated step may drop pivoting is what this
answers (``codegen._rodas_lu``).

    python3 docs/benchmarks/rodas_pivots.py
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

# the prints inserted into the copy's _lu: at its start, and after the pivot search of column c
START = """    n = W.shape[0]
    for c in range(n):
        p = c
"""
STARTED = """    n = W.shape[0]
    print("LU")
    for c in range(n):
        p = c
"""
SEARCH = """        piv[c] = p
"""
SCALAR = "RODAS_SCALAR_STATES = 6\n"
PRINTED = """        piv[c] = p
        other = 0.0
        for r in range(c + 1, n):
            other = max(other, abs(W[r, c]))
        if other > 0.0:
            print("MARGIN", c, abs(W[c, c]) / other)
        if p != c and c > 0:
            print("LATE", c)
"""

CHILD = """
import dataclasses, sys
from analog.backends.compiled.backend import prepare, run_kernel
from analog.backends.settings import CompiledSettings
from analog.circuit.single_valve import single_valve_circuit
from analog.model.params import ValveSystem, preset
from analog.scenes.scene import load_scene
from analog.scenes.single_valve import start_state

runs = []
for model in ("initial", "modified"):
    for b in (0.5, 2.0, 5.0, 20.0, 50.0):
        for q in (1.0, 4.0, 15.0):
            system = ValveSystem(preset(model, damping=b), q)
            circuit = single_valve_circuit(system, start_state(system, "closed"))
            for rtol in (1e-4, 1e-6):
                runs.append(("valve", f"{model}, b {b:g}, Q_in {q:g}", circuit, 10.0, CompiledSettings(rtol=rtol, atol=rtol * 1e-2)))
for name in ("sequencer", "pinch-damping", "pinch-tube", "rho-valve", "actuator-oscillator"):
    scene = load_scene(name)
    s = scene.settings_of("compiled")
    for rtol in sorted({s.rtol, 1e-4, 1e-5}):
        runs.append((name, "", scene.circuit, scene.duration_s, dataclasses.replace(s, rtol=rtol, atol=rtol * 1e-2)))
for case, detail, circuit, duration, settings in runs:
    p = prepare(circuit)
    for method in ("rodas4", "rosenbrock23"):
        print("RUN", case, method, settings.rtol, detail, sep="|", flush=True)
        r = run_kernel(p, duration, dataclasses.replace(settings, method=method))
        print("END", int(r.status), r.stats.steps, r.stats.rejected, len(p.ode.y0), flush=True)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-json", default=str(HERE / "rodas_pivots.json"))
    ap.add_argument("--out-md", default=str(HERE / "rodas_pivots.md"))
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for part in ("analog", "compare"):
            shutil.copytree(ROOT / part, Path(tmp) / part, ignore=shutil.ignore_patterns("__pycache__"))
        kernel = Path(tmp) / "analog" / "backends" / "compiled" / "kernel.py"
        text = kernel.read_text()
        assert text.count(SEARCH) == 1 and text.count(START) == 1, "kernel._lu changed: the probe's anchors are gone"
        # Rodas4 on arrays for every circuit, through _lu (the generated step is the same to the bit)
        assert text.count(SCALAR) == 1, "kernel.RODAS_SCALAR_STATES changed: the probe's anchor is gone"
        kernel.write_text(text.replace(SEARCH, PRINTED).replace(START, STARTED).replace(SCALAR, "RODAS_SCALAR_STATES = 0\n"))
        env = {**os.environ, "PYTHONPATH": tmp, "SOFTVALVE_CACHE_DIR": str(Path(tmp) / "cache")}
        out = subprocess.run([sys.executable, "-u", "-c", CHILD], env=env, cwd=tmp, check=True,
                             capture_output=True, text=True).stdout
    rows = _tally(out)
    report = {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"), "nproc": os.cpu_count(),
              "command": " ".join(["python3 docs/benchmarks/rodas_pivots.py", *(argv or sys.argv[1:])]), "rows": rows}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# The Rosenbrock methods' row swaps", "", f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; the kernel's runs from a copy whose `_lu` prints each factorisation's "
             "pivot margins (the smallest |diagonal| / largest |entry below| over its columns; below 1: a row swap)",
             "", "| case | states | method | runs | LUs | LUs with a row swap | with one after column 0 | "
             "smallest margin |", "|---|---:|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['states']} | {r['method']} | {r['runs']} | {r['lus']} | {r['swapped']} | "
                     f"{r['late']} | {r['margin']:.3g} |")
    lines += ["", "The valve rows sum its runs (both models, damping 0.5-50 N s/mm, Q_in 1-15 SLPM, rtol 1e-4 "
              "and 1e-6, 10 s from the closed start); a scene's its own rtol, 1e-4 and 1e-5."]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def _tally(out: str) -> list[dict]:
    """The child's prints summed by (case, method): factorisations, those with a swap, those with
    a swap after the first column, the smallest margin."""
    rows: dict[tuple, dict] = {}
    row = None
    swapped = late = False
    for line in out.splitlines():
        word = line.split("|")[0].split(" ")[0]
        if word == "RUN":
            _, case, method, *_ = line.split("|")
            row = rows.setdefault((case, method), {"case": case, "method": method, "runs": 0, "lus": 0,
                                                    "swapped": 0, "late": 0, "margin": math.inf, "states": 0})
            row["runs"] += 1
        elif word == "LU" and row is not None:
            row["lus"] += 1
            swapped = late = False
        elif word == "MARGIN" and row is not None:
            margin = float(line.split()[2])
            if margin < 1.0 and not swapped:
                row["swapped"] += 1
                swapped = True
            row["margin"] = min(row["margin"], margin)
        elif word == "LATE" and row is not None and not late:
            row["late"] += 1
            late = True
        elif word == "END" and row is not None:
            row["states"] = int(line.split()[4])
    return list(rows.values())


if __name__ == "__main__":
    sys.exit(main())

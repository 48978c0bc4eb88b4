"""Where the compiled back end's cold compile goes, per entry point, and what a batch kernel run on
Python threads (serial, nogil) costs against numba's ``parallel=True`` one.

Two builds: ``--before`` (default ``main``, read with ``git archive``: ``batch`` and
``basin_batch`` compiled with ``parallel=True``, a ``prange`` over the workers) and this tree
(``after``: the same kernels serial, each worker's stride run on a Python thread of its own by
``batch.on_workers``). Measured per build:

- cold: in a new process with empty compile caches (fresh ``SOFTVALVE_CACHE_DIR`` and
  ``NUMBA_CACHE_DIR``), the entry points compiled one after the other for the single valve
  (``circuit_code.entry``, after the circuit's own functions): the continuation's DOP853
  (``segment_kernel``, compiled at import), ``integrate``, ``integrate_stiff``, ``batch``,
  ``basin_batch``; the process's CPU seconds (user + sys) of each, and the wall seconds numba
  held its LLVM lock (``numba:llvm_lock`` events); ``--repeats`` series, the builds
  interleaved;
- warm: in a new process per round loading the cold series' cache, the 441-point mode map of
  ``mode_map.py`` (modified model, closed start, 30 s, rtol 1e-4) and a basin map of
  ``basins.py``'s figure (``--basin-n`` squared cells; rtol 1e-6), wall and CPU seconds of each
  and its results (statuses, modes, steps; the basin cells), which must be the same in both
  builds; ``--rounds`` rounds, the builds interleaved; medians and the median per-round ratio.

    python3 docs/benchmarks/cold_compile.py --repeats 1 --rounds 5
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
ENTRIES = ("segment", "integrate", "integrate_stiff", "batch", "basin_batch")

#: a child compiling the entry points in turn (argv: the names), one JSON line each
COLD = r"""
import json, resource, sys, time
from numba.core import event

def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime

from analog.backends.compiled import circuit_code as cc
from analog.backends.compiled.backend import prepare
from analog.circuit import single_valve_circuit
from compare import cases as cs

case = cs.oscillator(30.0)
p = prepare(single_valve_circuit(case.system, case.start))
m = p.module
for name in sys.argv[1:]:
    llvm = []
    c0, w0 = cpu(), time.perf_counter()
    with event.install_timer("numba:llvm_lock", llvm.append):
        if name == "segment":
            from analog.analysis.continuation import segment_kernel  # noqa: F401 -- compiled at import
        else:
            fns = (m.rhs, m.derived) if name == "integrate" else (m.rhs, m.jac, m.derived)
            cc._compiled_functions(fns, name)
            cc.entry(m.kernel, name)
    print(json.dumps({"entry": name, "cpu_s": cpu() - c0, "wall_s": time.perf_counter() - w0,
                      "llvm_lock_s": sum(llvm)}), flush=True)
"""

#: a child running the two maps once (argv: basin cells per side), one JSON line
WARM = r"""
import hashlib, json, sys, tempfile, time
from pathlib import Path
import numpy as np
from analog.analysis.basins import Axis, single_valve_basins
from analog.backends.settings import CompiledSettings
from analog.model.params import ValveSystem, preset
from analog.studies.sweep import SingleValveCase, run_sweep
sys.path.insert(0, sys.argv[2])
from docs.benchmarks.mode_map import GRID

n = int(sys.argv[1])
settings = CompiledSettings(rtol=1e-4, atol=1e-6)
case = SingleValveCase(model="modified", start="closed", duration_s=30.0, backend="compiled",
                       settings={"compiled": settings})
system = ValveSystem(preset("modified", damping=20.0), 15.0)
run_sweep(case, {"damping": [20.0], "q_in_slpm": [15.0]}, progress=False)  # loads the cached code
single_valve_basins(system, Axis("dp0", 0.0, 90.0, 4), Axis("x0", -9.2, 12.9, 4, "y"), separatrix=False)
out = {}
with tempfile.TemporaryDirectory() as tmp:
    w0, c0 = time.perf_counter(), time.process_time()
    res = run_sweep(case, GRID, out=Path(tmp) / "map", progress=False)
    out["map_wall_s"], out["map_cpu_s"] = time.perf_counter() - w0, time.process_time() - c0
rows = [(r["status"], r["mode"], r["steps"]) for r in res.rows]
out["map_points"] = len(rows)
out["map_steps"] = sum(r[2] for r in rows)
out["map_digest"] = hashlib.sha256(json.dumps(rows).encode()).hexdigest()[:16]
x, y = Axis("dp0", 0.0, 90.0, n), Axis("x0", -9.2, 12.9, n, "y")
w0, c0 = time.perf_counter(), time.process_time()
b = single_valve_basins(system, x, y, separatrix=False)
out["basin_wall_s"], out["basin_cpu_s"] = time.perf_counter() - w0, time.process_time() - c0
out["basin_steps"] = int(b.steps)
out["basin_digest"] = hashlib.sha256(np.ascontiguousarray(b.cells).tobytes()).hexdigest()[:16]
print(json.dumps(out))
"""


def _env(tree: Path, cache: Path) -> dict:
    return {
        **os.environ,
        "PYTHONPATH": str(tree),
        "SOFTVALVE_CACHE_DIR": str(cache / "softvalve"),
        "NUMBA_CACHE_DIR": str(cache / "numba"),
    }


def _cold(tree: Path, cache: Path) -> dict:
    """One cold series of ``tree`` into the empty folder ``cache``: entry -> its measures."""
    if cache.exists():
        shutil.rmtree(cache)
    cache.mkdir(parents=True)
    out = subprocess.run(
        [sys.executable, "-c", COLD, *ENTRIES],
        env=_env(tree, cache),
        cwd=tree,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return {r["entry"]: r for r in map(json.loads, out.strip().splitlines())}


def _warm(tree: Path, cache: Path, n: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", WARM, str(n), str(tree)],
        env=_env(tree, cache),
        cwd=tree,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="main", help="the git ref of the parallel=True build")
    ap.add_argument("--repeats", type=int, default=1, help="cold series per build")
    ap.add_argument("--rounds", type=int, default=5, help="warm rounds per build")
    ap.add_argument("--basin-n", type=int, default=100, help="basin map cells per side")
    ap.add_argument("--scratch", default=None, help="folder for the caches (default: a new temporary one)")
    ap.add_argument("--out-json", default=str(HERE / "cold_compile.json"))
    ap.add_argument("--out-md", default=str(HERE / "cold_compile.md"))
    args = ap.parse_args(argv)
    scratch = Path(args.scratch or tempfile.mkdtemp(prefix="cold_compile-"))
    before = scratch / "before-tree"
    if before.exists():
        shutil.rmtree(before)
    before.mkdir(parents=True)
    archive = subprocess.run(["git", "archive", args.before], cwd=ROOT, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(before)], input=archive, check=True)
    rev = subprocess.run(["git", "rev-parse", "--short", args.before], cwd=ROOT, check=True, capture_output=True, text=True)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "analog"], cwd=ROOT, capture_output=True, text=True).stdout
    trees = {"before": before, "after": ROOT}
    report: dict = {
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": "python3 docs/benchmarks/cold_compile.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "cores": os.cpu_count(),
        "before": f"{args.before} ({rev.stdout.strip()})",
        "after": head.stdout.strip() + (" + uncommitted changes" if dirty else ""),
        "cold": {b: [] for b in trees},
        "warm": {b: [] for b in trees},
        "load_avg": [],
    }
    for k in range(args.repeats):
        for b, tree in trees.items():
            report["cold"][b].append(_cold(tree, scratch / f"cache-{b}"))
            print(b, "cold", {e: round(r["cpu_s"], 1) for e, r in report["cold"][b][-1].items()}, flush=True)
    for k in range(args.rounds):
        for b, tree in trees.items():
            report["load_avg"].append(os.getloadavg()[0])
            report["warm"][b].append(_warm(tree, scratch / f"cache-{b}", args.basin_n))
            print(b, "warm", report["warm"][b][-1], flush=True)
    report["load_avg"].append(os.getloadavg()[0])
    cold = {b: {e: _median([s[e]["cpu_s"] for s in report["cold"][b]]) for e in ENTRIES} for b in trees}
    llvm = {b: {e: _median([s[e]["llvm_lock_s"] for s in report["cold"][b]]) for e in ENTRIES} for b in trees}
    warm = {b: {m: _median([r[m] for r in report["warm"][b]]) for m in report["warm"][b][0]
                if m.endswith("_s")} for b in trees}
    ratio = {m: _median([a[m] / b[m] for a, b in zip(report["warm"]["after"], report["warm"]["before"])])
             for m in warm["before"]}
    same = {
        m: all(r[m] == report["warm"]["before"][0][m] for b in trees for r in report["warm"][b])
        for m in ("map_digest", "map_steps", "basin_digest", "basin_steps")
    }
    report["summary"] = {"cold_cpu_s": cold, "cold_llvm_lock_s": llvm, "warm_median": warm,
                         "warm_ratio_after_to_before": ratio, "same_results": same}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# Cold compile of the compiled back end, per entry point",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['cores']}; 1-min load average "
        f"{min(report['load_avg']):.1f}..{max(report['load_avg']):.1f} (a shared machine: CPU seconds are the "
        "steadier measure)",
        f"- before: `{report['before']}` (`batch`, `basin_batch` with `parallel=True`); after: `{report['after']}` "
        "(serial kernels on Python threads)",
        "",
        f"## First compiles, empty caches ({args.repeats} series per build, interleaved; medians)",
        "",
        "In one new process, in this order (each entry point's callees that an earlier one compiled are "
        "loaded, not compiled again): CPU s (user + sys) / wall s numba held its LLVM lock",
        "",
        "| entry point | before | after |",
        "|---|---:|---:|",
    ]
    for e in ENTRIES:
        lines.append(f"| {e} | {cold['before'][e]:.1f} / {llvm['before'][e]:.1f} | "
                     f"{cold['after'][e]:.1f} / {llvm['after'][e]:.1f} |")
    lines.append(f"| all | {sum(cold['before'].values()):.1f} | {sum(cold['after'].values()):.1f} |")
    lines += [
        "",
        f"## Warm runs ({args.rounds} rounds, a new process each, the builds interleaved; medians)",
        "",
        f"The 441-point mode map (closed start, 30 s, rtol 1e-4) and a {args.basin_n} x {args.basin_n} basin map "
        "(Fig. 13 (i), rtol 1e-6), both builds on the same points:",
        "",
        "| measure | before | after | median ratio after / before |",
        "|---|---:|---:|---:|",
    ]
    for m in warm["before"]:
        lines.append(f"| {m} | {warm['before'][m]:.2f} | {warm['after'][m]:.2f} | {ratio[m]:.3f} |")
    lines += ["", "Same results in every round of both builds (statuses, modes and steps of the map's points; "
              f"the basin cells; steps): {all(same.values())} ({same})."]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

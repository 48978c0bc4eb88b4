"""Where the compiled back end's cold compile goes, per entry point, and what the candidates that
cut it cost a warm run.

Builds (``--build NAME=REF``, a git ref read with ``git archive``, or ``.`` for this checkout;
default ``before=main after=.``), each measured the same way:

- cold: in a new process with empty compile caches (fresh ``SOFTVALVE_CACHE_DIR`` and
  ``NUMBA_CACHE_DIR``), the entry points compiled one after the other for the single valve
  (``circuit_code.entry``, after the circuit's own functions): the continuation's DOP853
  (``segment_kernel``, compiled at import), ``integrate``, ``integrate_stiff``, ``batch``,
  ``basin_batch``; the process's CPU seconds (user + sys) of each, and the wall seconds numba
  held its LLVM lock (``numba:llvm_lock`` events); ``--repeats`` series, the builds
  interleaved;
- warm: in a new process per round loading the cold series' cache, the 441-point mode map of
  ``mode_map.py`` (modified model, closed start, 30 s, rtol 1e-4), a basin map of
  ``basins.py``'s figure (``--basin-n`` squared cells; rtol 1e-6), and one run of the 30 s
  oscillator by Dormand-Prince and by Rodas4 (the kernel alone, thread CPU, median of 21); wall
  and CPU seconds and the results (the map's statuses, modes and steps, the basin cells, steps),
  which must be the same in every build; ``--rounds`` rounds, the builds interleaved; medians
  and the median per-round ratio to the first build.

    python3 docs/benchmarks/cold_compile.py --build before=main --build threads=<commit> --build after=. \\
        --repeats 1 --rounds 7 --jobs 3
"""

from __future__ import annotations

import argparse
import ast
import concurrent.futures
import datetime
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
#: where the written analysis of ``--out-md`` starts (kept when the tables are made anew)
CHOICE = "## The choice"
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
# one run of the 30 s oscillator (rtol 1e-4) by each method, the kernel alone: thread CPU, median
from analog.backends.compiled import kernel as kn
from analog.backends.compiled.backend import prepare
from analog.circuit import single_valve_circuit
from compare import cases as cs
osc = cs.oscillator(30.0)
q = prepare(single_valve_circuit(osc.system, osc.start))
args = (q.ode.y0.astype(float), q.code0, 30.0, np.array(q.ode.circuit.breakpoints(30.0), float), q.ut, q.uv,
        q.un, q.k, q.sw_idx, q.sw_xo, q.n_turning, 1e-4, 1e-6, np.inf, 10_000_000, np.zeros(1, np.int64))
for key, call in (("dopri5", lambda: q.module.integrate(*args, False)),
                  ("rodas4", lambda: q.module.integrate_stiff(*args, 1))):
    call()
    times = []
    for _ in range(21):
        c0 = time.thread_time()
        r = call()
        times.append(time.thread_time() - c0)
    out[f"{key}_run_s"] = float(np.median(times))
    out[f"{key}_steps"] = int(r[2][kn.S_STEPS])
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


def _tree(ref: str, folder: Path) -> Path:
    """The tree of git ref ``ref`` (``.``: this checkout as it is) to run a build from."""
    if ref == ".":
        return ROOT
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    archive = subprocess.run(["git", "archive", ref], cwd=ROOT, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def _rev(ref: str) -> str:
    if ref == ".":
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True, capture_output=True,
                              text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "analog"], cwd=ROOT, capture_output=True,
                               text=True).stdout
        return head + (" + uncommitted changes" if dirty else "")
    return subprocess.run(["git", "rev-parse", "--short", ref], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout.strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", action="append", default=None, metavar="NAME=REF",
                    help="a build to measure (git ref, or . for this checkout); the first is the one the "
                         "ratios are to (default: before=main after=.)")
    ap.add_argument("--repeats", type=int, default=1, help="cold series per build")
    ap.add_argument("--rounds", type=int, default=5, help="warm rounds per build")
    ap.add_argument("--basin-n", type=int, default=100, help="basin map cells per side")
    ap.add_argument("--jobs", type=int, default=1, help="cold series run at once")
    ap.add_argument("--scratch", default=None, help="folder for the caches (default: a new temporary one)")
    ap.add_argument("--from-log", default=None,
                    help="make the tables from the printed lines of an earlier run (its log), running nothing")
    ap.add_argument("--out-json", default=str(HERE / "cold_compile.json"))
    ap.add_argument("--out-md", default=str(HERE / "cold_compile.md"))
    args = ap.parse_args(argv)
    if args.from_log:
        return _write(_from_log(Path(args.from_log)), args)
    scratch = Path(args.scratch or tempfile.mkdtemp(prefix="cold_compile-"))
    builds = dict(b.split("=", 1) for b in (args.build or ["before=main", "after=."]))
    trees = {b: _tree(ref, scratch / f"tree-{b}") for b, ref in builds.items()}
    report: dict = {
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": "python3 docs/benchmarks/cold_compile.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "cores": os.cpu_count(),
        "builds": {b: f"{ref} ({_rev(ref)})" for b, ref in builds.items()},
        "cold": {b: [] for b in trees},
        "warm": {b: [] for b in trees},
        "load_avg": [],
        "repeats": args.repeats,
        "rounds": args.rounds,
        "jobs": args.jobs,
        "basin_n": args.basin_n,
    }
    print("# " + json.dumps({k: v for k, v in report.items() if k not in ("cold", "warm", "load_avg")}), flush=True)
    for k in range(args.repeats):
        # the builds' series side by side (--jobs): CPU seconds are the measure, and a series is minutes
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            series = {b: pool.submit(_cold, tree, scratch / f"cache-{b}") for b, tree in trees.items()}
            for b, f in series.items():
                report["cold"][b].append(f.result())
                print(b, "cold", {e: round(r["cpu_s"], 1) for e, r in report["cold"][b][-1].items()}, flush=True)
    for k in range(args.rounds):
        for b, tree in trees.items():
            print("load", os.getloadavg()[0], flush=True)
            report["load_avg"].append(os.getloadavg()[0])
            report["warm"][b].append(_warm(tree, scratch / f"cache-{b}", args.basin_n))
            print(b, "warm", report["warm"][b][-1], flush=True)
    report["load_avg"].append(os.getloadavg()[0])
    return _write(report, args)


def _from_log(path: Path) -> dict:
    """The report of a run from its printed lines (``NAME cold {...}``, ``NAME warm {...}``, the
    ``# `` lines of its header): CPU seconds to 0.1 s, no LLVM lock times."""
    report: dict = {"cold": {}, "warm": {}, "load_avg": []}
    for line in path.read_text().splitlines():
        if line.startswith("# {"):
            report.update(json.loads(line[2:]))
            continue
        name, _, rest = line.partition(" ")
        kind, _, data = rest.partition(" ")
        if kind == "cold":
            d = ast.literal_eval(data)
            report["cold"].setdefault(name, []).append({e: {"cpu_s": v, "llvm_lock_s": float("nan")} for e, v in d.items()})
        elif name == "load":
            report["load_avg"].append(float(rest))
        elif kind == "warm":
            report["warm"].setdefault(name, []).append(ast.literal_eval(data))
    report["command"] += f" (tables: --from-log {path.name})"
    n = min(len(v) for v in report["warm"].values())
    report["warm"] = {b: v[:n] for b, v in report["warm"].items()}  # whole rounds only
    return report


def _write(report: dict, args) -> int:
    """The summary of ``report`` into it, the JSON and the Markdown written."""
    first = next(iter(report["cold"]))
    cold = {b: {e: _median([s[e]["cpu_s"] for s in report["cold"][b]]) for e in ENTRIES} for b in report['cold']}
    llvm = {b: {e: _median([s[e]["llvm_lock_s"] for s in report["cold"][b]]) for e in ENTRIES} for b in report['cold']}
    measures = [m for m in report["warm"][first][0] if m.endswith("_s")]
    warm = {b: {m: _median([r[m] for r in report["warm"][b]]) for m in measures} for b in report['cold']}
    ratio = {b: {m: _median([x[m] / y[m] for x, y in zip(report["warm"][b], report["warm"][first])])
                 for m in measures} for b in report['cold']}
    keys = [m for m in report["warm"][first][0] if not m.endswith("_s")]
    same = {m: all(r[m] == report["warm"][first][0][m] for b in report['cold'] for r in report["warm"][b]) for m in keys}
    report["summary"] = {"cold_cpu_s": cold, "cold_llvm_lock_s": llvm, "warm_median": warm,
                         "warm_median_ratio_to_" + first: ratio, "same_results": same}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    names = list(report['cold'])
    lines = [
        "# Cold compile of the compiled back end, per entry point",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['cores']}; 1-min load average "
        + (f"{min(report['load_avg']):.1f}..{max(report['load_avg']):.1f}" if report["load_avg"] else "not logged")
        + " (a shared machine: CPU seconds are the steadier measure)",
        "- Builds: " + "; ".join(f"`{b}` = `{r}`" for b, r in report["builds"].items()),
        "",
        f"## First compiles, empty caches ({report['repeats']} series per build, {report['jobs']} at a time; medians)",
        "",
        "In one new process, in this order (callees an earlier entry point compiled are loaded, not compiled "
        "again, but numba links their code into each caller and optimises it there once more): CPU s "
        "(user + sys) / wall s numba held its LLVM lock",
        "",
        "| entry point | " + " | ".join(names) + " |",
        "|---|" + "---:|" * len(names),
    ]
    for e in ENTRIES:
        lines.append(f"| {e} | " + " | ".join(f"{cold[b][e]:.1f} / {llvm[b][e]:.1f}".replace(" / nan", "")
                                              for b in names) + " |")
    lines.append("| all (CPU s) | " + " | ".join(f"{sum(cold[b].values()):.1f}" for b in names) + " |")
    lines += [
        "",
        f"## Warm runs ({len(report['warm'][first])} rounds, a new process each, the builds interleaved; medians)",
        "",
        f"`map`: the 441-point mode map (closed start, 30 s, rtol 1e-4); `basin`: a {report['basin_n']} x {report['basin_n']} "
        "basin map (Fig. 13 (i), rtol 1e-6); wall and process CPU s. `dopri5_run`, `rodas4_run`: one run of the "
        "30 s oscillator (rtol 1e-4) by the kernel, thread CPU s, median of 21. Ratio: the median per-round "
        f"ratio to `{first}`.",
        "",
        "| measure | " + " | ".join(names) + " | " + " | ".join(f"{b} / {first}" for b in names[1:]) + " |",
        "|---|" + "---:|" * (2 * len(names) - 1),
    ]
    for m in measures:
        lines.append(f"| {m} | " + " | ".join(f"{warm[b][m]:.4g}" for b in names) + " | "
                     + " | ".join(f"{ratio[b][m]:.3f}" for b in names[1:]) + " |")
    lines += ["", f"Same results in every round of every build ({', '.join(keys)}): {all(same.values())}"
              + ("" if all(same.values()) else f" ({same})") + "."]
    # the written analysis after the tables (``## The choice`` on) is kept when the tables are made anew
    md = Path(args.out_md)
    kept = md.read_text().partition(CHOICE)[1:] if md.exists() else ("", "")
    md.write_text("\n".join(lines) + "\n" + ("\n" + "".join(kept) if kept[0] else ""))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What a first compile of the compiled back end costs, before and after the integrators were
compiled once for all circuits (the circuit's field passed to them as a numba first-class
function), and what calling the field through a pointer costs a run.

Four builds of the same kernel, each compiled cold (a fresh, empty cache folder per repeat, each
compile in a process of its own, the builds interleaved repeat by repeat):

- ``inlined``: the code of ``--before`` (default ``main``; read with ``git archive``): one
  module per circuit structure, kernel.py's source followed by the circuit's field, which
  numba inlines into the explicit method's stage loop (the whole integrator compiled per
  structure);
- ``called``: the same module with the field a plain call and every ``inline="always"`` of
  the kernel removed (fewer inlined copies: the cheapest per-structure compile of that design,
  candidate B);
- ``shared``: this tree: the integrators compiled once per installation from a copy of
  kernel.py, the circuit's ``rhs``/``jac``/``derived`` compiled per structure and passed to them
  as first-class functions taking numpy arrays (candidate A);
- ``shared-pointers``: the code of ``--pointers``: the same, ``rhs`` and ``jac`` taking pointers
  to the arrays' data (candidate A, a variant tried and dropped).

Measured per build: the first run of the single valve (Dormand-Prince), a first run of a second
structure (the two-valve sequencer scene) after the single valve's code is in the cache, and the
first Rodas4 run (the stiff two-chamber circuit of ``tests/test_compiled.py``) after that; each
as wall time and as the child's CPU time (user + sys: the machine is shared, so the wall time
holds other processes' load). Then, in one process, the 30 s oscillator (initial model, Q_in 4
SLPM, b 20 N s/mm, closed start, rtol 1e-4) run by each build's compiled code on the same arrays,
``--rounds`` interleaved rounds: the medians and the median per-round ratio to ``inlined``.

    python3 docs/benchmarks/first_compile.py --repeats 3 --rounds 41
    python3 docs/benchmarks/first_compile.py --runs-again --keep /tmp/fc-keep --rounds 201

(the second measures the run cost again on a quieter machine, keeping the first's first runs).

It measured a design choice on the tree of the day: its ``shared`` build is the tree it runs
from, with the kernel's signature of then (the circuit's ``rhs``, ``jac`` and ``derived`` only;
the generated Dormand-Prince and Rodas4 steps came later). To rerun it, run it from a worktree
of that commit, with ``--before`` the main it branched from (59adf8c; that tree's own default,
``main``, is now this design)::

    git worktree add /tmp/first-compile 3925b32 && cd /tmp/first-compile
    python3 docs/benchmarks/first_compile.py --before 59adf8c --repeats 3 --rounds 41

From a later tree it stops with that advice (its builds would not be the ones it names).
"""

from __future__ import annotations

import argparse
import datetime
import functools
import importlib.util
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
BUILDS = ("inlined", "called", "shared", "shared-pointers")
SHARED = ("shared", "shared-pointers")
#: the first runs measured, in the order they run into one cache folder
STEPS = ("single valve, dopri5", "second structure (sequencer), dopri5", "stiff circuit, rodas4")


# ------------------------------------------------------------------ the circuits and arrays
def _circuits():
    from analog.circuit import Chamber, Circuit, FlowSource, Profile, Tube, single_valve_circuit
    from analog.scenes.scene import load_scene
    from compare import cases as cs
    case = cs.oscillator(30.0)
    stiff = Circuit((FlowSource("in", "a", Profile.constant(2.0)), Chamber("ca", "a", 0.06),
                     Tube("t1", "a", "m", 1.0, 1e-6), Tube("t2", "m", "b", 1.0, 1e-6), Chamber("cb", "b", 0.06),
                     Tube("vent", "b", "atm", 5.0)))
    return {STEPS[0]: (single_valve_circuit(case.system, case.start), 1.0, "dopri5"),
            STEPS[1]: (load_scene("sequencer").circuit, 1.0, "dopri5"),
            STEPS[2]: (stiff, 1.0, "rodas4")}


def _args(p, duration_s: float, rtol: float):
    """The kernel's arguments after the circuit's functions (as ``backend.run_kernel`` makes them)."""
    import numpy as np
    stops = np.array(p.ode.circuit.breakpoints(duration_s), float)
    return (p.ode.y0.astype(float), p.code0, float(duration_s), stops, p.ut, p.uv, p.un, p.k, p.sw_idx, p.sw_xo,
            p.n_turning, rtol, rtol * 1e-2, np.inf, 10_000_000, np.zeros(1, np.int64))


def _old_module(path: Path):
    """Import a module of the per-structure design (kernel + field in one file)."""
    name = path.stem
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _call(build: str, p, source: Path | None, args: tuple, method: str):
    """One kernel run of ``build``: the old module's integrators, or the shared ones."""
    if build in SHARED:
        fn = p.module.integrate if method == "dopri5" else p.module.integrate_stiff
    else:
        m = _old_module(source)
        fn = m.integrate if method == "dopri5" else m.integrate_stiff
    return fn(*args, False) if method == "dopri5" else fn(*args, 1)


# ------------------------------------------------------------------ the child processes
def child(build: str, step: str, sources: str) -> None:
    """Prepare ``step``'s circuit and run it once (compiling what the cache lacks); print the
    wall and CPU seconds of the run as JSON."""
    from analog.backends.compiled.backend import prepare
    circuit, duration, method = _circuits()[step]
    p = prepare(circuit)
    source = None if build in SHARED else Path(json.loads(sources)[step])
    args = _args(p, duration, 1e-6)
    r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    out = _call(build, p, source, args, method)
    r1, t1 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    assert out[3] == 0, f"{build} {step}: status {out[3]}"
    files = {"kernel": p.module.kernel.__file__, "circuit": p.module.generated.__file__} if build in SHARED else {}
    print(json.dumps({"wall_s": t1 - t0, "cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
                      **files}))


def _sources(before: Path, folder: Path) -> dict:
    """The per-structure modules of the ``inlined`` and ``called`` builds, written by the code of
    ``before`` (their text: ``codegen.module_source``), for every step's circuit."""
    code = ("import json, sys\n"
            "sys.path.insert(0, sys.argv[1])\n"
            "from analog.backends.compiled.codegen import module_source\n"
            "from analog.backends.ode.assemble import assemble\n"
            "sys.path.insert(0, sys.argv[2])\n"
            "from docs.benchmarks.first_compile import _circuits\n"
            "out = {}\n"
            "for step, (circuit, _, _) in _circuits().items():\n"
            "    ode = assemble(circuit)\n"
            "    out[step] = [module_source(ode), module_source(ode, inline_field=False)]\n"
            "print(json.dumps(out))\n")
    env = {**os.environ, "PYTHONPATH": str(before)}
    texts = json.loads(subprocess.run([sys.executable, "-c", code, str(before), str(ROOT)], env=env, check=True,
                                      capture_output=True, text=True).stdout)
    paths: dict = {"inlined": {}, "called": {}}
    for k, (step, (inlined, called)) in enumerate(texts.items()):
        called = called.replace(', inline="always")', ")")   # nothing inlined at all
        for build, text in (("inlined", inlined), ("called", called)):
            path = folder / f"bench_{build}_{k}.py"
            path.write_text(text)
            paths[build][step] = str(path)
    return paths


def _cold_series(build: str, sources: dict, scratch: Path, tree: Path) -> dict:
    """The three first runs of ``build`` into one fresh cache folder (and fresh copies of the old
    modules, whose machine code numba keeps beside them)."""
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    mine = {}
    for step, src in sources.get(build, {}).items():
        dst = scratch / Path(src).name
        shutil.copy(src, dst)
        mine[step] = str(dst)
    env = {**os.environ, "SOFTVALVE_CACHE_DIR": str(scratch / "cache"), "PYTHONPATH": str(tree)}
    env.pop("NUMBA_CACHE_DIR", None)
    out = {}
    for step in STEPS:
        proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", build, step, json.dumps(mine)],
                              env=env, capture_output=True, text=True, cwd=ROOT)
        if proc.returncode != 0:
            raise RuntimeError(f"{build} {step}: {proc.stderr[-2000:]}")
        out[step] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


# ------------------------------------------------------------------ the run cost, one process
def run_costs(sources: dict, rounds: int, tmp: Path, files: dict) -> dict:
    """The 30 s oscillator at rtol 1e-4 by each build on the same arrays, interleaved rounds:
    times (s) per build, and the numbers checked equal. ``files``: the shared builds' kernel
    copy and circuit module of the single valve (their machine code in their cache folders)."""
    import numpy as np

    from analog.backends.compiled.backend import prepare
    from analog.circuit import single_valve_circuit
    from compare import cases as cs
    case = cs.oscillator(30.0)
    p = prepare(single_valve_circuit(case.system, case.start))
    args = _args(p, 30.0, 1e-4)
    fns = {}
    for build in ("inlined", "called"):   # their machine code is in their last cold series' folder
        m = _old_module(tmp / f"scratch-{build}" / Path(sources[build][STEPS[0]]).name)
        fns[build] = functools.partial(m.integrate, *args, False)
    for build in SHARED:
        k, c = _old_module(Path(files[build]["kernel"])), _old_module(Path(files[build]["circuit"]))
        k.integrate.compile(k.SIGNATURES["integrate"])
        k.integrate.disable_compile()
        fns[build] = functools.partial(k.integrate, c.rhs, c.derived, *args, False)
    first = {b: fn() for b, fn in fns.items()}
    for b in BUILDS:
        assert np.array_equal(first[b][1], first["inlined"][1]), f"{b}: other numbers than inlined"
    times: dict = {b: [] for b in BUILDS}
    cpu: dict = {b: [] for b in BUILDS}
    for r in range(rounds):
        for b in BUILDS[r % len(BUILDS):] + BUILDS[:r % len(BUILDS)]:
            t0, c0 = time.perf_counter(), time.thread_time()
            fns[b]()
            c1, t1 = time.thread_time(), time.perf_counter()
            times[b].append(t1 - t0)
            cpu[b].append(c1 - c0)
    return {"steps": int(first["shared"][2][1]), "times": times, "thread_cpu": cpu}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="cold series per build")
    ap.add_argument("--rounds", type=int, default=41, help="interleaved rounds of the run cost")
    ap.add_argument("--before", default="59adf8c", help="the git revision of the per-structure design")
    ap.add_argument("--pointers", default="1b82a28", help="the git revision of the shared kernel on pointers")
    ap.add_argument("--out-json", default=str(HERE / "first_compile.json"))
    ap.add_argument("--out-md", default=str(HERE / "first_compile.md"))
    ap.add_argument("--keep", help="work in this folder and keep it (the builds' code, for --runs-again)")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--from-json", action="store_true", help="only write the page again from --out-json")
    ap.add_argument("--runs-again", action="store_true",
                    help="keep --out-json's first runs and measure the run cost again (each build's single valve "
                         "compiled once more into a fresh folder first)")
    args = ap.parse_args(argv)
    if "STEP = types.FunctionType" in (ROOT / "analog" / "backends" / "compiled" / "kernel.py").read_text():
        print("first_compile.py compares the designs as of commit 3925b32; run it from a worktree of that "
              "commit (see its docstring)", file=sys.stderr)
        return 2
    if args.child:
        child(*args.child)
        return 0
    if args.from_json:
        Path(args.out_md).write_text(render(json.loads(Path(args.out_json).read_text())))
        return 0
    earlier = json.loads(Path(args.out_json).read_text()) if args.runs_again else None
    with tempfile.TemporaryDirectory(prefix="first-compile-") as scratch:
        tmp = Path(args.keep or scratch)
        kept = tmp / "files.json"
        if earlier and kept.exists():   # the builds of an earlier --keep: measure their runs alone
            sources, files = json.loads(kept.read_text())
            os.environ["SOFTVALVE_CACHE_DIR"] = str(tmp / "scratch-shared" / "cache")
            return _report(args, argv, earlier["cold"], run_costs(sources, args.rounds, tmp, files), earlier)
        tmp.mkdir(parents=True, exist_ok=True)
        trees = {"inlined": ROOT, "called": ROOT, "shared": ROOT}
        for name, rev in (("before", args.before), ("pointers", args.pointers)):
            shutil.rmtree(tmp / name, ignore_errors=True)
            (tmp / name).mkdir()
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "analog", "compare"], check=True,
                                     capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(tmp / name)], input=archive, check=True)
        trees["shared-pointers"] = tmp / "pointers"
        sources = _sources(tmp / "before", tmp)
        cold: dict = {b: {s: [] for s in STEPS} for b in BUILDS}
        files: dict = {}
        for r in range(1 if earlier else args.repeats):
            for b in BUILDS[r % len(BUILDS):] + BUILDS[:r % len(BUILDS)]:
                for step, v in _cold_series(b, sources, tmp / f"scratch-{b}", trees[b]).items():
                    if step == STEPS[0] and b in SHARED:
                        files[b] = {"kernel": v.pop("kernel"), "circuit": v.pop("circuit")}
                    cold[b][step].append({k: v[k] for k in ("wall_s", "cpu_s")})
                print(f"repeat {r + 1}: {b} done", file=sys.stderr, flush=True)
        if earlier:   # the first runs of the earlier report; the run cost of this one
            cold, args.repeats = earlier["cold"], earlier["repeats"]
        kept.write_text(json.dumps([sources, files]))
        os.environ["SOFTVALVE_CACHE_DIR"] = str(tmp / "scratch-shared" / "cache")
        costs = run_costs(sources, args.rounds, tmp, files)
    return _report(args, argv, cold, costs, earlier)


def _report(args, argv, cold: dict, costs: dict, earlier: dict | None) -> int:
    """Write the JSON and the page of one measurement."""
    report = {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "load_avg": os.getloadavg(), "repeats": args.repeats, "rounds": args.rounds,
              "before": args.before, "pointers": args.pointers,
              "command": "python3 docs/benchmarks/first_compile.py " + " ".join(argv or sys.argv[1:]),
              "first_runs_command": (earlier.get("first_runs_command") or earlier["command"]) if earlier else None,
              "first_runs_date": (earlier.get("first_runs_date") or earlier["date"]) if earlier else None,
              "cold": cold, "steps": costs["steps"], "times": costs["times"], "thread_cpu": costs["thread_cpu"]}
    t, c = costs["times"], costs["thread_cpu"]
    report["median"] = {b: {s: {k: statistics.median(v[k] for v in cold[b][s]) for k in ("wall_s", "cpu_s")}
                            for s in STEPS} for b in BUILDS}
    report["run_ms"] = {b: 1e3 * statistics.median(t[b]) for b in BUILDS}
    report["run_cpu_ms"] = {b: 1e3 * statistics.median(c[b]) for b in BUILDS}
    # the ratio of the thread's CPU times: other processes' load does not count in them
    report["run_ratio"] = {b: statistics.median(x / y for x, y in zip(c[b], c["inlined"])) for b in BUILDS}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    text = render(report)
    Path(args.out_md).write_text(text)
    print(text)
    return 0


def render(report: dict) -> str:
    """The page of a report: the medians, the ratios, and what they decided."""
    med, run_ms, ratio = report["median"], report["run_ms"], report["run_ratio"]
    cpu = {b: {s: med[b][s]["cpu_s"] for s in STEPS} for b in BUILDS}
    one, two, stiff = STEPS
    lines = ["# First compile of the compiled back end", "",
             f"- Command: `{report['command']}`" + (f" (the first runs: `{report['first_runs_command']}`, "
                                                      f"{report['first_runs_date']})"
                                                      if report.get("first_runs_command") else ""),
             f"- Date: {report['date']}; cores: {report['nproc']}; load average at the end "
             f"{', '.join(f'{x:.1f}' for x in report['load_avg'])} (other processes shared the machine: the CPU "
             "seconds are the steadier measure)",
             f"- {report['repeats']} cold series per build, the builds interleaved; medians. `inlined`: "
             f"`{report['before']}`'s per-structure module; `called`: the same with no inlining at all; "
             f"`shared`: this tree (shipped); `shared-pointers`: `{report['pointers']}`.", "",
             "## The builds", "",
             "- `inlined` (before): one module per circuit structure, kernel.py's source followed by the circuit's "
             "field, which numba inlines into the explicit method's stage loop; every integrator is compiled again "
             "for every structure.",
             "- `called` (candidate B, fewer specialisations of that design): the same module with the field a plain "
             "call and every `inline=\"always\"` removed, the cheapest per-structure compile that design allows.",
             "- `shared` (candidate A, shipped): the integrators compiled once per installation from a copy of "
             "kernel.py, for an explicit signature whose circuit functions are numba first-class functions "
             "(`types.FunctionType`); the circuit's `rhs`/`jac`/`derived` compiled per structure and passed as "
             "arguments, taking numpy arrays.",
             "- `shared-pointers` (candidate A, a variant): the same with `rhs` and `jac` taking pointers to the "
             "arrays' first elements (four pointers through the function pointer instead of four array "
             "structures).", "",
             "## First runs", "",
             "Into one empty cache folder, in this order, each in a new process (the second and third find the "
             "first's code in the cache): wall s / CPU s", "",
             "| first run | " + " | ".join(BUILDS) + " |", "|---|" + "---:|" * len(BUILDS)]
    for s in STEPS:
        lines.append(f"| {s} | " + " | ".join(f"{med[b][s]['wall_s']:.1f} / {med[b][s]['cpu_s']:.1f}"
                                              for b in BUILDS) + " |")
    lines += ["", "## The run", "",
              f"The 30 s oscillator at rtol 1e-4 ({report['steps']} steps, the same numbers from every build), "
              f"{report['rounds']} interleaved rounds in one process; the ratio is of the kernel thread's CPU "
              "time (`time.thread_time`, which other processes' load does not enter), per round:", "",
              "| build | median wall [ms] | median thread CPU [ms] | median ratio to inlined |", "|---|---:|---:|---:|"]
    lines += [f"| {b} | {run_ms[b]:.3f} | {report['run_cpu_ms'][b]:.3f} | {ratio[b]:.3f} |" for b in BUILDS]
    if report.get("note"):
        lines += ["", f"Note: {report['note']}."]
    lines += ["", "## The choice", "",
              f"`shared`. A new circuit structure compiles in {cpu['shared'][two]:.1f} CPU s (the two-valve "
              f"sequencer, against {cpu['inlined'][two]:.1f} inlined and {cpu['called'][two]:.1f} called), because "
              f"only its three small functions compile; the integrators compile once per installation "
              f"({cpu['shared'][one]:.1f} CPU s with the first circuit's field, where `inlined` paid "
              f"{cpu['inlined'][one]:.1f} for every structure), and Rodas4 once more when it is first needed "
              f"({cpu['shared'][stiff]:.1f}, against {cpu['inlined'][stiff]:.1f}).", "",
              f"The price is the call through a function pointer, which neither numba nor LLVM can inline: the "
              f"run takes {ratio['shared']:.3f}x the inlined kernel's time ({ratio['shared-pointers']:.3f}x with "
              f"pointers to the arrays' data, so the arrays stay). Candidate B does not reach seconds: with no "
              f"inlining at all a structure still compiles its integrator ({cpu['called'][one]:.1f} CPU s for the "
              f"single valve, {cpu['called'][two]:.1f} for the sequencer), although it runs fastest "
              f"({ratio['called']:.3f}x; presumably LLVM still inlines a direct call, unlike a call through a "
              f"pointer). The shared kernel keeps its small helpers inlined (`inline=\"always\"`), which costs "
              f"compile time once per installation there.", "",
              "What numba did on the way (numba 0.68):", "",
              "- A jitted function passed as an argument to a lazily compiled function is typed as its own "
              "dispatcher type: every circuit would compile, and miss the cache for, another specialisation. With "
              "an explicit signature holding `types.FunctionType` it is converted to a function pointer at the "
              "call, and the one compiled version is cached and loaded in a new process (including the "
              "batch kernels, `parallel=True` then, whose `prange` body takes the functions too; since "
              "`cold_compile.md` they are serial kernels run on one Python thread per core, and the Rosenbrock "
              "steps are called, not inlined). The entry points are compiled "
              "for that signature on first use and their compiling is then turned off "
              "(`circuit_code.entry`), so that nothing compiles at import.",
              "- `kk[:nk] = k` in the generated `derived` pulled in numba's broadcasting assignment and its error "
              "messages, which numba does not cache: about 8 s of every new structure's compile (a loop now).",
              "- The circuit's functions are compiled when first passed: `jac` only when a Rosenbrock method runs.",
              ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

"""Where the time of a segment's variational integration goes (``hybrid.segment_flow``), and
what three ways of compiling it save, on the cycle of the modified model at Q_in = 15 SLPM,
damping 200 N s/mm (rho = 0; two segments, traced parameters damping and Q_in), rtol 1e-10,
atol 1e-12, dense output on (as the continuation asks):

- ``scipy``: scipy's DOP853 on a Python right-hand side calling the family's three lambdified
  functions (rates, Jacobian, parameter derivatives; the path before, kept as the fallback);
- ``scipy + one lambdify``: the same with one sympy lambdify (cse) returning all three;
- ``scipy + numba rhs``: scipy's DOP853 calling one numba function for the whole augmented
  right-hand side (``segment_kernel._rhs`` on the generated field);
- ``numba DOP853``: the whole integration compiled (``segment_kernel.integrate``, as shipped).

Warm timings in interleaved rounds (medians), ratios to ``scipy`` from the same rounds; the
parts of one right-hand side evaluation timed alone; the generated module's compile time and its
load from numba's disk cache in fresh processes with empty cache folders.

    python3 docs/benchmarks/segment_flow.py --rounds 15
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
PARAMS = [200.0, 15.0]
DVALUES = [1.0, 1.0]


def _cycle():
    """(family, segments, starts, durations) of the stable cycle, as tests/test_segment_cycles."""
    import numpy as np

    from analog.analysis.continuation.family import Family
    from analog.analysis.continuation.hybrid import segments_of
    from analog.analysis.continuation.run import single_valve_family_circuit
    from analog.analysis.periodic_orbit import periodic_orbit
    from analog.analysis.shooting import ShootingProblem
    from analog.circuit.parameters import with_value
    from analog.model.params import ValveSystem, preset
    circuit = with_value(single_valve_family_circuit(ValveSystem(preset("modified"), PARAMS[1])),
                         "valve__damping", PARAMS[0])
    orbit = periodic_orbit(circuit, transient_s=60.0)
    sh = ShootingProblem(circuit)
    t, y = sh.run(np.array([orbit.state[n] for n in sh.state_names]), orbit.period_s)
    fam = Family(circuit, ["valve__damping", "in__q_slpm"])
    segs, starts, durations = segments_of(fam, t, y, list(fam.start))
    return fam, segs, starts, durations


def _one_lambdify(fam, branches):
    """The field as one sympy lambdify (cse) returning rates, Jacobian and parameter derivatives."""
    import numpy as np
    import sympy as sp

    from analog.model.derivative import jacobian
    args = fam.ode._args
    exprs = list(fam.ode.expressions(branches))
    ks = [a for a in args if a.name.startswith("k_")]
    fmu = [[sp.Add(*[sp.diff(e, ks[i]) for i in g]) for g in fam.indices] for e in exprs]
    fn = sp.lambdify(args, [exprs, jacobian(exprs, args[:fam.n]), fmu], "math", cse=True)
    const = tuple(fam.constants(PARAMS))

    def parts(y):
        f, j, m = fn(*y, *const)
        return np.array(f, float), np.array(j, float), np.array(m, float)
    return parts


def _scipy_with(parts, fam, y0, duration):
    """scipy's DOP853 on the augmented system with ``parts(y) -> (f, J, f_mu)``."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from analog.analysis.continuation.hybrid import ATOL, RTOL
    n, p = fam.n, len(DVALUES)
    scale = np.asarray(DVALUES)

    def rhs(_t, z):
        rate, jac, fmu = parts(z[:n])
        phi, s = z[n:n + n * n].reshape(n, n), z[n + n * n:].reshape(n, p)
        return np.concatenate([rate, (jac @ phi).ravel(), (jac @ s + fmu[:, :p] * scale).ravel()])
    z0 = np.concatenate([y0, np.eye(n).ravel(), np.zeros(n * p)])
    return solve_ivp(rhs, (0.0, duration), z0, method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True)


def _numba_rhs(fam, module):
    """The compiled augmented right-hand side as scipy calls it: ``segment_kernel._rhs`` on the
    generated field, bound in one numba function (compiled here, once) so that a call passes
    only arrays."""
    import numba as nb
    import numpy as np

    from analog.analysis.continuation import segment_kernel
    n, p, g = fam.n, len(DVALUES), len(fam.indices)
    c, scale = fam.constants(PARAMS), np.asarray(DVALUES)
    w = np.empty(n + n * n + n * g)
    parts, augmented = module.parts, segment_kernel._rhs

    @nb.njit
    def bound(z, c, scale, w, out):
        augmented(parts, z, c, scale, n, p, g, w, out)

    def rhs(_t, z):
        out = np.empty(len(z))
        bound(z, c, scale, w, out)
        return out
    rhs(0.0, np.zeros(n + n * n + n * p))
    return rhs


def _scipy_numba_rhs(fam, rhs, y0, duration):
    """scipy's DOP853 calling the compiled augmented right-hand side ``rhs``."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from analog.analysis.continuation.hybrid import ATOL, RTOL
    n, p = fam.n, len(DVALUES)
    z0 = np.concatenate([y0, np.eye(n).ravel(), np.zeros(n * p)])
    return solve_ivp(rhs, (0.0, duration), z0, method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True)


def _python_rhs(f, fy, fmu, n):
    """The right-hand side of the scipy path (``hybrid.scipy_segment_flow``'s), alone."""
    import numpy as np
    scale = np.asarray(DVALUES)
    p = len(DVALUES)

    def rhs(_t, z):
        y = z[:n]
        rate, jac, mu = f(y), fy(y), fmu(y)[:, :p] * scale
        phi, s = z[n:n + n * n].reshape(n, n), z[n + n * n:].reshape(n, p)
        return np.concatenate([rate, (jac @ phi).ravel(), (jac @ s + mu).ravel()])
    return rhs


def _time(fn, number: int = 1) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


_COMPILE = """
import json, sys, time
import numpy as np
t0, c0 = time.perf_counter(), time.process_time()
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hybrid import Segment, segment_flow
from analog.analysis.continuation.run import single_valve_family_circuit
from analog.circuit.parameters import with_value
from analog.model.params import ValveSystem, preset
spec = json.loads(sys.argv[1])
system = ValveSystem(preset("modified"), spec["q"])
circuit = with_value(single_valve_family_circuit(system), "valve__damping", spec["b"])
fam = Family(circuit, ["valve__damping", "in__q_slpm"])
out = {"imports_and_family": [time.perf_counter() - t0, time.process_time() - c0]}
for i, (branches, y0, T) in enumerate(spec["segments"]):
    seg = Segment(tuple(branches), 0)
    t1, c1 = time.perf_counter(), time.process_time()
    fam.segment_module(seg.branches)
    t2, c2 = time.perf_counter(), time.process_time()
    segment_flow(fam, seg, np.array(y0), T, spec["params"], spec["dvalues"], dense=True)
    t3, c3 = time.perf_counter(), time.process_time()
    out[f"render_{i}"] = [t2 - t1, c2 - c1]
    out[f"first_call_{i}"] = [t3 - t2, c3 - c2]
print(json.dumps(out))
"""


def _compile_times(segs, starts, durations) -> list[dict]:
    """Fresh processes with empty cache folders (numba's and the generated modules'): the first
    compiles the integrator with the first combination's field, then the second combination's
    field alone; the second process loads all from the cache."""
    spec = json.dumps({"q": PARAMS[1], "b": PARAMS[0], "params": PARAMS, "dvalues": DVALUES,
                       "segments": [[list(s.branches), list(map(float, y)), float(T)]
                                    for s, y, T in zip(segs, starts, durations)]})
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "SOFTVALVE_CACHE_DIR": tmp, "NUMBA_CACHE_DIR": tmp, "PYTHONPATH": str(HERE.parents[1])}
        for label in ("empty cache (numba compiles)", "warm cache (numba loads)"):
            r = subprocess.run([sys.executable, "-c", _COMPILE, spec], env=env, capture_output=True, text=True,
                               check=True)
            out.append({"run": label, **json.loads(r.stdout.strip().splitlines()[-1])})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--out-json", default=str(HERE / "segment_flow.json"))
    ap.add_argument("--out-md", default=str(HERE / "segment_flow.md"))
    args = ap.parse_args(argv)
    import numpy as np

    from analog.analysis.continuation.hybrid import scipy_segment_flow, segment_flow
    load_start = os.getloadavg()
    fam, segs, starts, durations = _cycle()
    methods = ["scipy", "scipy + one lambdify", "scipy + numba rhs", "numba DOP853"]
    rows, parts_rows = [], []
    for i, seg in enumerate(segs):
        y0, T = starts[i], durations[i]
        module = fam.segment_module(seg.branches)
        one = _one_lambdify(fam, seg.branches)
        numba_rhs = _numba_rhs(fam, module)
        runs = {
            "scipy": lambda: scipy_segment_flow(fam, seg, y0, T, PARAMS, DVALUES, dense=True),
            "scipy + one lambdify": lambda: _scipy_with(one, fam, y0, T),
            "scipy + numba rhs": lambda: _scipy_numba_rhs(fam, numba_rhs, y0, T),
            "numba DOP853": lambda: segment_flow(fam, seg, y0, T, PARAMS, DVALUES, dense=True),
        }
        ref = runs["scipy"]()
        ref_z = ref[3].y[:, -1]
        results = {}
        for name, fn in runs.items():   # warm-up, and each method's result against scipy's
            r = fn()
            if isinstance(r, tuple):
                z, nfev = np.concatenate([r[0], r[1].ravel(), r[2].ravel()]), r[3].nfev
            else:
                z, nfev = r.y[:, -1], r.nfev
            rel = np.abs(z - ref_z) / (1e-12 + np.abs(ref_z))
            results[name] = {"nfev": int(nfev), "max_rel_diff": float(np.max(rel))}
        times: dict[str, list[float]] = {m: [] for m in methods}
        ratios: dict[str, list[float]] = {m: [] for m in methods}
        for r in range(args.rounds):
            order = methods if r % 2 == 0 else methods[::-1]
            got = {m: _time(runs[m], 1 if m.startswith("scipy") else 20) for m in order}
            for m in methods:
                times[m].append(got[m])
                ratios[m].append(got["scipy"] / got[m])
        for m in methods:
            med = statistics.median(times[m])
            rows.append({"segment": i, "branches": "/".join(seg.branches), "duration_s": float(T), "method": m,
                         "median_ms": med * 1e3, "per_rhs_us": med / results[m]["nfev"] * 1e6,
                         "speedup_vs_scipy": statistics.median(ratios[m]), **results[m]})
        # the parts of one evaluation (at the segment's start)
        f, fy, fmu = fam.field_at(seg.branches, PARAMS)
        z0 = np.concatenate([y0, np.eye(fam.n).ravel(), np.zeros(fam.n * len(DVALUES))])
        n = fam.n
        phi, s = np.eye(n), np.zeros((n, 2))
        python_rhs = _python_rhs(f, fy, fmu, n)
        jac, rate, fm = fy(y0), f(y0), fmu(y0)[:, :2]
        parts = {"lambdified rates f": lambda: f(y0), "lambdified Jacobian f_y": lambda: fy(y0),
                 "lambdified f_mu (one function per constant)": lambda: fmu(y0),
                 "one lambdify (cse) of all three": lambda: one(y0),
                 "products and np.concatenate": lambda: np.concatenate([rate, (jac @ phi).ravel(),
                                                                       (jac @ s + fm).ravel()]),
                 "numba rhs called from Python": lambda: numba_rhs(0.0, z0),
                 "the whole Python rhs (scipy path)": lambda: python_rhs(0.0, z0)}
        pt: dict[str, list[float]] = {k: [] for k in parts}
        for _ in range(args.rounds):
            for k, fn in parts.items():
                pt[k].append(_time(fn, 2000))
        scipy_row = next(r for r in rows if r["segment"] == i and r["method"] == "scipy")
        row = {"segment": i, **{k: statistics.median(v) * 1e6 for k, v in pt.items()},
               "scipy's whole cost per rhs": scipy_row["per_rhs_us"]}
        row["scipy's own share per rhs (whole less the Python rhs)"] = \
            row["scipy's whole cost per rhs"] - row["the whole Python rhs (scipy path)"]
        parts_rows.append(row)
    compile_rows = _compile_times(segs, starts, durations)
    load_end = os.getloadavg()
    data = {"date": datetime.date.today().isoformat(), "rounds": args.rounds, "params": PARAMS,
            "load_start": load_start, "load_end": load_end, "cpus": os.cpu_count(),
            "rows": rows, "parts_us": parts_rows, "compile": compile_rows}
    Path(args.out_json).write_text(json.dumps(data, indent=1) + "\n")
    _write_md(Path(args.out_md), _markdown(data))
    print(_markdown(data))
    return 0


#: the line of segment_flow.md below which this script writes; the text above it is kept
MARK = "<!-- the tables below are written by docs/benchmarks/segment_flow.py -->"


def _write_md(path: Path, tables: str) -> None:
    """Write ``tables`` below ``MARK`` in ``path``, keeping what stands above it."""
    head = path.read_text().split(MARK)[0] if path.exists() and MARK in path.read_text() else ""
    path.write_text(head + MARK + "\n\n" + tables)


def _markdown(d: dict) -> str:
    lines = ["## One segment", "",
             "Measured by `python3 docs/benchmarks/segment_flow.py --rounds "
             f"{d['rounds']}` on {d['date']} ({d['cpus']} cores, shared; load average "
             f"{d['load_start'][0]:.1f} at the start, {d['load_end'][0]:.1f} at the end). "
             "Modified model, Q_in = 15 SLPM, damping 200 N s/mm, rho = 0: the stable cycle's two segments, "
             "traced parameters damping and Q_in (n = 2 states, z of 10 components), rtol 1e-10, "
             "atol 1e-12, dense output on. Medians of interleaved rounds; the speed-up is the median of the "
             "per-round ratios; `max rel diff` is the largest relative difference of the end z from scipy's.", "",
             "| segment | method | right-hand sides | median ms | µs per rhs | speed-up | max rel diff |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in d["rows"]:
        lines.append(f"| {r['segment']} ({r['branches']}, {r['duration_s']:.3f} s) | {r['method']} | {r['nfev']} | "
                     f"{r['median_ms']:.3g} | {r['per_rhs_us']:.3g} | {r['speedup_vs_scipy']:.3g}x | "
                     f"{r['max_rel_diff']:.1e} |")
    lines += ["", "Parts of one right-hand side evaluation (µs, medians; scipy's own share is its whole cost "
              "per evaluation, from the table above, less the Python right-hand side):", "",
              "| part | " + " | ".join(f"segment {p['segment']}" for p in d["parts_us"]) + " |",
              "| --- | " + " | ".join("---:" for _ in d["parts_us"]) + " |"]
    for k in d["parts_us"][0]:
        if k != "segment":
            lines.append(f"| {k} | " + " | ".join(f"{p[k]:.3g}" for p in d["parts_us"]) + " |")
    lines += ["", "Compile and load, fresh processes with empty cache folders (numba's and the generated "
              "modules'), wall / CPU seconds of the process (the machine is shared: CPU is the cost). The first "
              "segment's first call compiles the integrator (once for every circuit and combination); field: "
              "sympy's derivatives, cse and printing of a combination's field and its compile (a numba cfunc, "
              "compiled on import):", "",
              "| run | imports and family | field 1 | first call 1 | field 2 | first call 2 |",
              "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in d["compile"]:
        cells = [f"{r[k][0]:.2f} / {r[k][1]:.2f}"
                 for k in ("imports_and_family", "render_0", "first_call_0", "render_1", "first_call_1")]
        lines.append(f"| {r['run']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())

"""The compiled back end's ``auto`` choice between Dormand-Prince and Rodas4: the old rule (the
stiffness test with the step-count threshold, then a restart from t = 0 with Rodas4) against the
new one (the predicted cost of the rest of the run, switching mid-run both ways), and the weights
the cost model uses.

Two worker processes, one per rule: the old rule is the package at ``--old-ref`` (a detached git
worktree made for the run), the new one this tree. Rounds are interleaved (old and new in turn,
the order swapped each round); the ratios are medians of per-round ratios old / new wall time.
Cases, 30 s each:

- the 441-point mode map of the modified model from the equilibrium start (``run_sweep`` on the
  grid of ``mode_map.py``, rtol 1e-4, atol 1e-6), its modes compared point by point;
- the oscillator (initial model, Q_in 4 SLPM, b 20 N s/mm, closed start: ``compiled_speed.py``);
- a low-damping valve (modified, b 2 N s/mm, Q_in 1 SLPM, closed start);
- a start beside a stable equilibrium (modified, b 20 N s/mm, Q_in 15 SLPM, equilibrium start);

the single runs at rtol 1e-4 (atol 1e-6) and at the default settings (rtol 1e-8, atol 1e-10),
each timed as the median of 5 calls of ``simulate_valve`` per round.

Weights: one field evaluation, one Jacobian, one LU, one solve of the single valve (2 states) and
of the sequencer (5 states), each in a compiled loop through the same function pointers as the
kernel, medians of 7 rounds.

    python3 docs/benchmarks/stiff_choice.py --rounds 5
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
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
#: the last commit with the step-count rule (the branch that brought the cost rule started there)
OLD_REF = "0634064"

WORKER = r"""
import json, sys, time
import numpy as np
from analog.backends.settings import CompiledSettings
from analog.backends.simulate import simulate_valve
from analog.model.params import InitialState, ValveSystem, preset
from analog.scenes.single_valve import start_state
from analog.studies.sweep import SingleValveCase, run_sweep
import analog.backends.compiled.batch as batch

GRID = {"damping": list(np.geomspace(2.0, 2000.0, 21)), "q_in_slpm": list(np.linspace(1.0, 40.0, 21))}
methods = []
_run_batch = batch.run_batch
def _recording(*a, **k):
    rows = _run_batch(*a, **k)
    methods.extend(r["method"] for r in rows)
    return rows
batch.run_batch = _recording

def single(name):
    model, damping, q, start = {"oscillator": ("initial", 20.0, 4.0, "closed"),
                                "low damping": ("modified", 2.0, 1.0, "closed"),
                                "beside equilibrium": ("modified", 20.0, 15.0, "equilibrium")}[name]
    s = ValveSystem(preset(model, damping=damping), q)
    return s, (InitialState.closed(s.valve) if start == "closed" else start_state(s, "equilibrium"))

def run(case, rtol):
    settings = {"compiled": CompiledSettings(rtol=rtol, atol=rtol * 1e-2)}
    if case == "map":
        c = SingleValveCase(model="modified", start="equilibrium", duration_s=30.0, backend="compiled", settings=settings)
        methods.clear()
        t0 = time.perf_counter()
        res = run_sweep(c, GRID, progress=False)
        wall = time.perf_counter() - t0
        modes = {f"{r['damping']:.9g},{r['q_in_slpm']:.9g}": r["mode"] for r in res.rows}
        return {"wall_s": wall, "modes": modes, "steps": int(sum(r["steps"] for r in res.rows)),
                "methods": {m: methods.count(m) for m in sorted(set(methods))}}
    s, x0 = single(case)
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        r = simulate_valve(s, x0, 30.0, "compiled", settings=settings).raise_for_status()
        walls.append(time.perf_counter() - t0)
    st = r.stats
    ros = st.get("rosenbrock_steps", st["steps"] if "rodas4" in st["method"] else 0)
    return {"wall_s": statistics.median(walls), "method": st["method"], "steps": st["steps"],
            "rejected": st["rejected"], "nfev": st["nfev"], "rosenbrock_steps": ros,
            "switches": st.get("switches", 1 if "stiff" in st["method"] else 0),
            "p_final_kpa": float(r.traces[next(iter(r.traces))][-1])}

import statistics
for line in sys.stdin:
    case, rtol = line.rstrip("\n").split("\t")
    print(json.dumps(run(case, float(rtol))), flush=True)
"""

CASES = [("map", 1e-4)] + [(c, r) for c in ("oscillator", "low damping", "beside equilibrium") for r in (1e-4, 1e-8)]


class Worker:
    """A Python process running ``WORKER`` on the package at ``tree``."""

    def __init__(self, tree: Path) -> None:
        env = dict(os.environ, PYTHONPATH=str(tree))
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, env=env, cwd=str(tree))

    def run(self, case: str, rtol: float) -> dict:
        self.proc.stdin.write(f"{case}\t{rtol}\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def weights() -> dict:
    """ns per field evaluation, Jacobian, LU and solve (and per whole step of each method) of the
    single valve and the sequencer, in compiled loops through the kernel's function pointers."""
    import time

    import numba as nb
    import numpy as np
    from numba import types

    from analog.backends.compiled import kernel as kn
    from analog.backends.compiled.backend import prepare
    from analog.circuit import single_valve_circuit
    from analog.scenes.scene import load_scene
    from compare import cases as cs

    @nb.njit(nogil=True, error_model="numpy")
    def parts(rhs, jac, code, y, ut, uv, un, kk, reps, what):
        n = y.shape[0]
        u = np.empty(un.shape[0])
        out, b, f0, fnew = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        J, W, piv = np.empty((n, n)), np.empty((n, n)), np.empty(n, np.int64)
        K, ytmp, ynew, err = np.empty((7, n)), np.empty(n), np.empty(n), np.empty(n)
        S, C, T = np.empty((8, n)), np.empty((3, n)), np.zeros(n)
        kn.field(rhs, code, 0.0, y, ut, uv, un, u, kk, f0)
        K[0, :] = f0
        if un.shape[0] > 0:
            kn.inputs_at(0.0, ut, uv, un, u)
        jac(code, 0.0, y, u, kk, J)
        for i in range(n):
            for j in range(n):
                W[i, j] = (1e3 if i == j else 0.0) - J[i, j]
        kn._lu(W, piv)
        acc = 0.0
        for r in range(reps):
            t = 1e-9 * r
            if what == 0:
                kn.field(rhs, code, t, y, ut, uv, un, u, kk, out)
                acc += out[0]
            elif what == 1:
                if un.shape[0] > 0:
                    kn.inputs_at(t, ut, uv, un, u)
                jac(code, t, y, u, kk, J)
                acc += J[0, 0]
            elif what == 2:
                for i in range(n):
                    for j in range(n):
                        W[i, j] = (1e3 if i == j else 0.0) - J[i, j] * (1.0 + t)
                kn._lu(W, piv)
                acc += W[0, 0]
            elif what == 3:
                for i in range(n):
                    b[i] = f0[i] + t
                kn._lusolve(W, piv, b)
                acc += b[0]
            elif what == 4:
                acc += kn._dp_stages(rhs, code, t, y, 1e-3, K, ytmp, ynew, err, ut, uv, un, u, kk, 1e-4, 1e-6)
            else:
                kn._rodas_step(rhs, jac, code, t, y, 1e-3, f0, T, ut, uv, un, u, kk, J, W, piv, S, ynew, fnew, err, C)
                acc += ynew[0]
        return acc

    _I, _V, _M, _IV = types.int64, types.float64[::1], types.float64[:, ::1], types.int64[::1]
    parts.compile((kn.RHS, kn.JAC, _I, _V, _M, _M, _IV, _V, _I, _I))
    parts.disable_compile()
    names = ("field", "jacobian", "lu", "solve", "dopri5_step", "rodas4_step")
    osc = cs.oscillator()
    out = {}
    for label, circuit in (("single valve", single_valve_circuit(osc.system, osc.start)),
                           ("sequencer", load_scene("sequencer").circuit)):
        p = prepare(circuit)
        kk = p.module.derived(p.k)
        y = p.ode.y0.astype(float) + 0.5
        reps = 200_000
        times = {w: [] for w in range(6)}
        for _ in range(7):
            for w in range(6):
                t0 = time.perf_counter()
                parts(p.module.rhs, p.module.jac, int(p.code0), y, p.ut, p.uv, p.un, kk, reps, w)
                times[w].append((time.perf_counter() - t0) / reps * 1e9)
        ns = {names[w]: statistics.median(v) for w, v in times.items()}
        out[label] = {"states": int(p.ode.y0.shape[0]), "ns": ns,
                      "in_fields": {k: v / ns["field"] for k, v in ns.items()}}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--old-ref", default=OLD_REF)
    ap.add_argument("--out-json", default=str(HERE / "stiff_choice.json"))
    ap.add_argument("--out-md", default=str(HERE / "stiff_choice.md"))
    args = ap.parse_args(argv)
    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rounds": args.rounds, "old_ref": args.old_ref,
              "command": "python3 docs/benchmarks/stiff_choice.py " + " ".join(argv or sys.argv[1:])}
    report["weights"] = weights()
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old_tree), args.old_ref],
                       check=True, capture_output=True)
        try:
            workers = {"old": Worker(old_tree), "new": Worker(ROOT)}
            for w in workers.values():  # warm-up: loads (or compiles) each tree's kernel
                for case, rtol in CASES:
                    w.run(case, rtol)
            rounds = []
            for r in range(args.rounds):
                order = ("old", "new") if r % 2 == 0 else ("new", "old")
                row = {}
                for case, rtol in CASES:
                    for side in order:
                        row[f"{case} {rtol:g} {side}"] = workers[side].run(case, rtol)
                rounds.append(row)
                print(f"round {r + 1}/{args.rounds}", flush=True)
            for w in workers.values():
                w.close()
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old_tree)], check=False)
    cases = {}
    for case, rtol in CASES:
        key = f"{case} {rtol:g}"
        old, new = rounds[-1][f"{key} old"], rounds[-1][f"{key} new"]
        ratios = [rw[f"{key} old"]["wall_s"] / rw[f"{key} new"]["wall_s"] for rw in rounds]
        entry = {"rtol": rtol, "old_over_new_median": statistics.median(ratios), "ratios": ratios,
                 "old_wall_s": statistics.median(rw[f"{key} old"]["wall_s"] for rw in rounds),
                 "new_wall_s": statistics.median(rw[f"{key} new"]["wall_s"] for rw in rounds)}
        if case == "map":
            diff = sorted(k for k in old["modes"] if old["modes"][k] != new["modes"].get(k))
            entry.update(points=len(new["modes"]), mode_differences=diff, old_steps=old["steps"],
                         new_steps=new["steps"], old_methods=old["methods"], new_methods=new["methods"])
        else:
            entry.update(old={k: v for k, v in old.items() if k != "wall_s"},
                         new={k: v for k, v in new.items() if k != "wall_s"})
        cases[key] = entry
    report["cases"] = cases
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    Path(args.out_md).write_text(render(report))
    print(f"wrote {args.out_json} and {args.out_md}")
    return 0


def render(report: dict) -> str:
    """The report as markdown."""
    lines = ["# auto's choice between Dormand-Prince and Rodas4: step count against cost", "",
             f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; cores: {report['nproc']}; {report['rounds']} interleaved rounds after a "
             f"warm-up; old rule: the package at {report['old_ref']} (step-count test, restart from t = 0)", ""]
    m = report["cases"]["map 0.0001"]
    lines += ["## The 441-point mode map (modified model, equilibrium start, rtol 1e-4)", "",
              "| rule | median wall [s] | steps (all points) | points per method |", "|---|---:|---:|---|",
              f"| old | {m['old_wall_s']:.2f} | {m['old_steps']} | "
              + ", ".join(f"{k}: {v}" for k, v in m["old_methods"].items()) + " |",
              f"| new | {m['new_wall_s']:.2f} | {m['new_steps']} | "
              + ", ".join(f"{k}: {v}" for k, v in m["new_methods"].items()) + " |", "",
              f"Old / new wall time, median of per-round ratios: **{m['old_over_new_median']:.2f}x**. "
              f"Modes differing between the rules: {len(m['mode_differences'])} of {m['points']}"
              + (f" ({', '.join(m['mode_differences'])})" if m["mode_differences"] else "") + ".", "",
              "## Single runs (30 s)", "",
              "| case | rtol | rule | method | steps (Rodas4) | rejected | switches | field evals | median wall [ms] "
              "| old / new |", "|---|---:|---|---|---:|---:|---:|---:|---:|---:|"]
    for key, c in report["cases"].items():
        if key.startswith("map"):
            continue
        name = key.rsplit(" ", 1)[0]
        for side in ("old", "new"):
            r = c[side]
            ratio = f"**{c['old_over_new_median']:.2f}x**" if side == "new" else ""
            lines.append(f"| {name} | {c['rtol']:g} | {side} | {r['method']} | {r['steps']} ({r['rosenbrock_steps']}) "
                         f"| {r['rejected']} | {r['switches']} | {r['nfev']} | {c[f'{side}_wall_s'] * 1e3:.2f} "
                         f"| {ratio} |")
    lines += ["", "The old rule's switch is a restart: its steps and field evaluations include the explicit "
              "attempt's.", "", "## The cost model's weights", "",
              "| circuit | states | field [ns] | Jacobian | LU | solve | Dormand-Prince step | Rodas4 step |",
              "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for label, w in report["weights"].items():
        f = w["in_fields"]
        lines.append(f"| {label} | {w['states']} | {w['ns']['field']:.0f} | {f['jacobian']:.2f} | {f['lu']:.2f} | "
                     f"{f['solve']:.2f} | {f['dopri5_step']:.2f} | {f['rodas4_step']:.2f} |")
    lines += ["", "(in field evaluations, but the field column; the steps include their own arithmetic). The "
              "kernel's weights (`W_JAC, W_LU, W_SOLVE = 0.9, 0.3, 0.4`, a Rodas4 step 9.6 fields against 6 for "
              "Dormand-Prince) were set from an earlier run of this measurement (0.87, 0.31, 0.38 of a 210 ns "
              "field); the spread between runs is inside the 1.5x margin a switch needs.", "",
              "Reading: the old rule restarts only when more than 20 000 explicit steps are left, so beside a "
              "stable equilibrium it stays explicit at the stability limit; the new one probes Rodas4 there and "
              "goes on by it. On the oscillator at rtol 1e-4 the run switches twice a cycle (50 switches in 25 "
              "cycles; the stiffness test fires in the mildly stiff closed phase); at rtol 1e-8 nothing "
              "switches."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())

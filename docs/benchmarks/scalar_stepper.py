"""Where a compiled Dormand-Prince step's time goes: the shared kernel's ``integrate`` against a
hand-written scalar Dormand-Prince 5(4), on the 30 s oscillator's valve (initial model, Q_in
4 SLPM, b 20 N s/mm, 2 states), warm, in one process.

Two tables at each of rtol 1e-4 and 1e-5 (atol rtol / 100), Dormand-Prince. The whole
oscillator (events, turning points): the kernel before the generated scalar step (``--before``:
its ``kernel.py`` at that revision, six field calls through a function pointer a step, stages
in ``K[s]`` rows) against the kernel now (one call a step of the circuit's generated
``dp_step``). And the steps alone, without events (the valve held on one branch, no valves for
the kernel to watch, no turning points), where every variant takes the same steps to the bit
(checked), so that per-step costs compare (the open branch from Delta p 30 kPa, x 2 mm,
settling on the regulation equilibrium in 30 s):

- ``kernel before`` and ``kernel now``: the shipped ``integrate`` of each;
- ``arrays, pointer``: the kernel's loop copied here (``K[s]`` rows, ``_norm``, the field through
  a function pointer);
- ``arrays, direct``: the same with the field called directly (numba links it in, LLVM may
  inline it): the pointer's cost;
- ``arrays, direct, no views``: the field into one scratch array copied into K by index: the
  cost of the ``K[s]`` views (each a reference-counted array);
- ``dp_step, pointer``: the circuit's generated ``dp_step`` (what ``kernel now`` calls) through a
  function pointer, with only the step control around it (no output, events, checks);
- ``dp_step, direct``: the same called directly: the pointer's cost for one call a step;
- ``dp_step, pointer, output``: ``dp_step, pointer`` with the kernel's output point of each
  step (``_put``, the room grown by ``_grow`` when full);
- ``scalar, _norm``: the stages on local scalars, the field on scalars (``field_at``, generated),
  the error through an array and ``_norm``;
- ``scalar``: all on scalars (the hand-written stepper), the same step control.

Each call is timed by the thread's CPU time (``time.thread_time``: other processes' load does not
enter it), rounds interleaved (the order rotated each round), ratios the medians of per-round
ratios (to ``kernel before`` of the same method on the oscillator, to ``scalar`` for the steps
alone). The oscillator's ``auto`` rows are the back end's default method (Dormand-Prince and
Rodas4 switched by cost). The committed output was measured while Rodas4 still ran on arrays; it
has a generated step of its own since, measured in ``rodas_stepper.md``, so a re-run's ``auto``
rows include that step too.

    python3 docs/benchmarks/scalar_stepper.py --rounds 31
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numba as nb
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent

# the steps-alone runs: held on the open branch (code 1) from Delta p 30 kPa, x 2 mm (settling
# on the regulation equilibrium), for 30 s; a bound on their steps
CODE, START, T_END, MAX_STEPS = 1, (30.0, 2.0), 30.0, 1_000_000


def before_kernel(rev: str):
    """``kernel.py`` at git revision ``rev``, imported from the cache folder as the back end does."""
    from analog.backends.compiled import records
    from analog.backends.compiled.circuit_code import kernel_name
    from analog.backends.compiled.run_cache import cache_dir, import_generated

    source = subprocess.run(["git", "show", f"{rev}:analog/backends/compiled/kernel.py"], cwd=ROOT, check=True,
                            capture_output=True, text=True).stdout
    name = kernel_name(source, Path(records.__file__).read_text(), nb.__version__)
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(source)
    k = import_generated(name, path)
    # for its signature only, as ``circuit_code.entry``: a call with the circuit's dispatchers
    # converts them to function pointers instead of compiling a version with the field inlined
    for entry in (k.integrate, k.integrate_stiff):
        entry.compile(k.SIGNATURES[entry.__name__])
        entry.disable_compile()
    return k


def variants(gen):
    """The hand-written steppers on the generated module ``gen`` (its ``rhs`` and ``field_at``)."""
    from analog.backends.compiled import kernel as kn

    A, B, E = kn.DP_TABLEAU
    # the field as a function pointer, as the kernel takes it (compiled for this signature only)
    signature = (kn.RHS, nb.types.int64, kn._V, nb.types.float64, kn._V) + (nb.types.float64,) * 3
    step_signature = (kn.STEP,) + signature[1:]
    step_direct = gen.dp_step
    rhs_direct, field_at = gen.rhs, gen.field_at

    def make_arrays(call_pointer: bool, views: bool):
        @nb.njit(signature, error_model="numpy")
        def run(rhs, code, y0, t_end, kk, rtol, atol, h):
            n = y0.shape[0]
            y, ytmp, ynew, err, f = y0.copy(), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
            u = np.empty(0)
            K = np.empty((7, n))
            if call_pointer:
                rhs(code, 0.0, y, u, kk, K[0])
            else:
                rhs_direct(code, 0.0, y, u, kk, K[0])
            t, facold, steps, rejected = 0.0, 1e-4, 0, 0
            was_rejected = False
            while t < t_end and steps + rejected < MAX_STEPS:
                if t + h >= t_end - 1e-12 * max(1.0, abs(t_end)):
                    h = t_end - t
                for s in range(1, 7):
                    z = ytmp if s < 6 else ynew  # stages 2-6, then the solution and f there
                    for i in range(n):
                        acc = 0.0
                        for j in range(s):
                            acc += (A[s, j] if s < 6 else B[j]) * K[j, i]
                        z[i] = y[i] + h * acc
                    if views:
                        if call_pointer:
                            rhs(code, t, z, u, kk, K[s])
                        else:
                            rhs_direct(code, t, z, u, kk, K[s])
                    else:
                        rhs_direct(code, t, z, u, kk, f)
                        for i in range(n):
                            K[s, i] = f[i]
                for i in range(n):
                    acc = 0.0
                    for j in range(7):
                        acc += E[j] * K[j, i]
                    err[i] = h * acc
                en = kn._norm(err, y, ynew, rtol, atol)
                fac11 = en ** (0.2 - 0.75 * kn.PI_BETA)
                if not math.isfinite(en) or en > 1.0:
                    rejected += 1
                    h = h * 0.2 if not math.isfinite(en) else h / min(5.0, fac11 / 0.9)
                    was_rejected = True
                    continue
                steps += 1
                t = t + h if t + h < t_end else t_end
                y[:] = ynew
                K[0, :] = K[6]
                fac = fac11 / facold**kn.PI_BETA
                facold = max(en, 1e-4)
                h_new = h / max(0.1, min(5.0, fac / 0.9))
                h = min(h_new, h) if was_rejected else h_new
                was_rejected = False
            return y, steps, rejected

        return run

    @nb.njit(error_model="numpy")
    def scalar(code, y0, t_end, kk, rtol, atol, h, arrays_norm):
        # two states, on local scalars; the sums in the kernel's order (to the bit the same steps)
        y0_, y1_ = y0[0], y0[1]
        k00, k01 = field_at(code, y0_, y1_, kk)
        err, ya, yb = np.empty(2), np.empty(2), np.empty(2)
        t, facold, steps, rejected = 0.0, 1e-4, 0, 0
        was_rejected = False
        while t < t_end and steps + rejected < MAX_STEPS:
            if t + h >= t_end - 1e-12 * max(1.0, abs(t_end)):
                h = t_end - t
            k10, k11 = field_at(code, y0_ + h * (0.0 + A[1, 0] * k00), y1_ + h * (0.0 + A[1, 0] * k01), kk)
            k20, k21 = field_at(code, y0_ + h * (0.0 + A[2, 0] * k00 + A[2, 1] * k10),
                                y1_ + h * (0.0 + A[2, 0] * k01 + A[2, 1] * k11), kk)
            k30, k31 = field_at(code, y0_ + h * (0.0 + A[3, 0] * k00 + A[3, 1] * k10 + A[3, 2] * k20),
                                y1_ + h * (0.0 + A[3, 0] * k01 + A[3, 1] * k11 + A[3, 2] * k21), kk)
            k40, k41 = field_at(code, y0_ + h * (0.0 + A[4, 0] * k00 + A[4, 1] * k10 + A[4, 2] * k20 + A[4, 3] * k30),
                                y1_ + h * (0.0 + A[4, 0] * k01 + A[4, 1] * k11 + A[4, 2] * k21 + A[4, 3] * k31), kk)
            k50, k51 = field_at(code, y0_ + h * (0.0 + A[5, 0] * k00 + A[5, 1] * k10 + A[5, 2] * k20 + A[5, 3] * k30
                                               + A[5, 4] * k40),
                                y1_ + h * (0.0 + A[5, 0] * k01 + A[5, 1] * k11 + A[5, 2] * k21 + A[5, 3] * k31
                                           + A[5, 4] * k41), kk)
            n0 = y0_ + h * (0.0 + B[0] * k00 + B[1] * k10 + B[2] * k20 + B[3] * k30 + B[4] * k40 + B[5] * k50)
            n1 = y1_ + h * (0.0 + B[0] * k01 + B[1] * k11 + B[2] * k21 + B[3] * k31 + B[4] * k41 + B[5] * k51)
            k60, k61 = field_at(code, n0, n1, kk)
            e0 = h * (0.0 + E[0] * k00 + E[1] * k10 + E[2] * k20 + E[3] * k30 + E[4] * k40 + E[5] * k50 + E[6] * k60)
            e1 = h * (0.0 + E[0] * k01 + E[1] * k11 + E[2] * k21 + E[3] * k31 + E[4] * k41 + E[5] * k51 + E[6] * k61)
            if arrays_norm:
                err[0], err[1], ya[0], ya[1], yb[0], yb[1] = e0, e1, y0_, y1_, n0, n1
                en = kn._norm(err, ya, yb, rtol, atol)
            else:
                s = 0.0
                sc = atol + rtol * max(abs(y0_), abs(n0))
                s += (e0 / sc) ** 2
                sc = atol + rtol * max(abs(y1_), abs(n1))
                s += (e1 / sc) ** 2
                en = math.sqrt(s / 2)
            fac11 = en ** (0.2 - 0.75 * kn.PI_BETA)
            if not math.isfinite(en) or en > 1.0:
                rejected += 1
                h = h * 0.2 if not math.isfinite(en) else h / min(5.0, fac11 / 0.9)
                was_rejected = True
                continue
            steps += 1
            t = t + h if t + h < t_end else t_end
            y0_, y1_, k00, k01 = n0, n1, k60, k61
            fac = fac11 / facold**kn.PI_BETA
            facold = max(en, 1e-4)
            h_new = h / max(0.1, min(5.0, fac / 0.9))
            h = min(h_new, h) if was_rejected else h_new
            was_rejected = False
        out = np.empty(2)
        out[0], out[1] = y0_, y1_
        return out, steps, rejected

    def make_step_loop(call_pointer: bool, output: bool):
        @nb.njit(step_signature, error_model="numpy")
        def run(step, code, y0, t_end, kk, rtol, atol, h):
            # the generated dp_step in the kernel's arrays, the step control alone around it
            n = y0.shape[0]
            y, ytmp, ynew = y0.copy(), np.empty(n), np.empty(n)
            K, U = np.empty((7, n)), np.empty((7, 0))
            T, Y, count = np.empty(4096), np.empty((4096, n)), 0
            rhs_direct(code, 0.0, y, np.empty(0), kk, K[0])
            t, facold, steps, rejected = 0.0, 1e-4, 0, 0
            was_rejected = False
            while t < t_end and steps + rejected < MAX_STEPS:
                if t + h >= t_end - 1e-12 * max(1.0, abs(t_end)):
                    h = t_end - t
                if call_pointer:
                    en = step(code, h, y, K, U, kk, ynew, ytmp, rtol, atol)
                else:
                    en = step_direct(code, h, y, K, U, kk, ynew, ytmp, rtol, atol)
                fac11 = en ** (0.2 - 0.75 * kn.PI_BETA)
                if not math.isfinite(en) or en > 1.0:
                    rejected += 1
                    h = h * 0.2 if not math.isfinite(en) else h / min(5.0, fac11 / 0.9)
                    was_rejected = True
                    continue
                steps += 1
                t = t + h if t + h < t_end else t_end
                for i in range(n):
                    y[i] = ynew[i]
                    K[0, i] = K[6, i]
                if output:  # the kernel's output point of each step (its arrays grown when full)
                    if count == T.shape[0]:
                        T, Y = kn._grow(T, Y, count)
                    count = kn._put(T, Y, count, t, y)
                fac = fac11 / facold**kn.PI_BETA
                facold = max(en, 1e-4)
                h_new = h / max(0.1, min(5.0, fac / 0.9))
                h = min(h_new, h) if was_rejected else h_new
                was_rejected = False
            return y, steps, rejected

        return run

    @nb.njit(error_model="numpy")
    def first_step(code, y0, t_end, kk, rtol, atol, ut, uv, un):
        # Hairer's initial step, as the kernel's integrate takes it
        n = y0.shape[0]
        K, u = np.empty((7, n)), np.empty(0)
        rhs_direct(code, 0.0, y0, u, kk, K[0])
        return kn._initial_step(rhs_direct, code, y0, K, np.empty(n), t_end, np.inf, ut, uv, un, u, kk, rtol, atol)

    return make_arrays, make_step_loop, scalar, first_step


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=31)
    ap.add_argument("--before", default="378870d", help="the revision of the kernel before the scalar step")
    ap.add_argument("--out-json", default=str(HERE / "scalar_stepper.json"))
    ap.add_argument("--out-md", default=str(HERE / "scalar_stepper.md"))
    args = ap.parse_args(argv)
    from analog.backends.compiled import kernel as kn
    from analog.backends.compiled.backend import prepare, run_kernel
    from analog.backends.settings import CompiledSettings
    from analog.circuit.single_valve import single_valve_circuit
    from compare import cases as cs

    case = cs.oscillator(30.0)
    p = prepare(single_valve_circuit(case.system, case.start))
    gen = p.module.generated
    old = before_kernel(args.before)
    make_arrays, make_step_loop, scalar, first_step = variants(gen)
    arrays = {key: make_arrays(*key) for key in ((True, True), (False, True), (False, False))}
    step_loops = {key: make_step_loop(*key) for key in ((True, False), (False, False), (True, True))}
    steppers = (arrays, step_loops, scalar, first_step)
    control = np.zeros(1, np.int64)
    report: dict = {"tables": {}}
    lines: list[str] = []
    for rtol in (1e-4, 1e-5):
        settings = CompiledSettings(rtol=rtol, atol=rtol * 1e-2, method="dopri5")
        run_kernel(p, 30.0, settings)  # compiled, the circuit's functions too
        full_runs, alone_runs = _runs(p, old, steppers, settings, control, kn)
        a = settings.atol
        groups = {"oscillator": [["kernel before", "kernel now"], ["kernel before, auto", "kernel now, auto"]],
                  "steps alone": [list(alone_runs)]}
        for title, runs, base in (("oscillator", full_runs, "kernel before"), ("steps alone", alone_runs, "scalar")):
            steps = _same_steps(runs, groups[title], kn)
            load0 = os.getloadavg()[0]
            times = interleaved_rounds(runs, args.rounds)
            load1 = os.getloadavg()[0]
            med = {n: statistics.median(v) for n, v in times.items()}
            # the auto rows to the auto run of the kernel before
            of = {n: f"{base}, auto" if n.endswith(", auto") else base for n in runs}
            ratio = {n: statistics.median([x / b for x, b in zip(times[n], times[of[n]])]) for n in runs}
            report["tables"][f"{title}, rtol {rtol:g}"] = {"steps": steps, "median_cpu_s": med, "ratio_to": base,
                                                          "ratios": ratio, "times_s": times, "load": [load0, load1]}
            lines += [f"## {title}, rtol {rtol:g} (atol {a:g})", "",
                      f"Load (1 min) {load0:.1f} before, {load1:.1f} after.", "",
                      f"| run | steps (accepted + rejected) | median thread CPU [ms] | per step [ns] | "
                      f"median ratio to {base}{' (of the same method)' if title == 'oscillator' else ''} |",
                      "|---|---:|---:|---:|---:|"]
            lines += [f"| {n} | {steps[n][0]} + {steps[n][1]} | {med[n] * 1e3:.3f} | "
                      f"{med[n] / sum(steps[n]) * 1e9:.0f} | {ratio[n]:.2f} |" for n in runs]
            lines.append("")
    report.update({"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                   "nproc": os.cpu_count(), "rounds": args.rounds, "before": args.before,
                   "command": "python3 docs/benchmarks/scalar_stepper.py " + " ".join(argv or sys.argv[1:])})
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    head = ["# The compiled Dormand-Prince step: the kernel against a hand-written scalar stepper", "",
            f"- Command: `{report['command']}`",
            f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} interleaved rounds after a warm-up, "
            f"one process; each call timed by its thread's CPU time; kernel before: `{args.before}`", ""]
    Path(args.out_md).write_text("\n".join(head + lines))
    print("\n".join(head + lines))
    return 0


def _runs(p, old, steppers, settings, control, kn):
    """The calls of both tables at ``settings``: (oscillator runs, steps-alone runs), by name."""
    from analog.backends.compiled.backend import kernel_args

    arrays, step_loops, scalar, first_step = steppers
    gen, code = p.module.generated, p.module
    full = (*kernel_args(p, 30.0, settings, control), False)
    y0 = np.array(START)
    alone = (y0, CODE, T_END, np.zeros(0), p.ut, p.uv, p.un, p.k, np.zeros(0, np.int64),
             np.zeros(0), 0) + full[11:]
    kk = gen.derived(p.k)
    a, r = settings.atol, settings.rtol
    t_first = first_step(CODE, y0, T_END, kk, r, a, p.ut, p.uv, p.un)
    full_runs = {
        "kernel before": lambda: old.integrate(gen.rhs, gen.derived, *full),
        "kernel now": lambda: code.integrate(*full),
        # the back end's default method: Dormand-Prince and Rodas4 switched by cost
        "kernel before, auto": lambda: old.integrate_stiff(gen.rhs, gen.jac, gen.derived, *full[:-1], old.AUTO),
        "kernel now, auto": lambda: code.integrate_stiff(*full[:-1], kn.AUTO),
    }
    alone_runs = {
        "kernel before": lambda: old.integrate(gen.rhs, gen.derived, *alone),
        "kernel now": lambda: code.integrate(*alone),
        "arrays, pointer": lambda: arrays[True, True](gen.rhs, CODE, y0, T_END, kk, r, a, t_first),
        "arrays, direct": lambda: arrays[False, True](gen.rhs, CODE, y0, T_END, kk, r, a, t_first),
        "arrays, direct, no views": lambda: arrays[False, False](gen.rhs, CODE, y0, T_END, kk, r, a, t_first),
        "dp_step, pointer, output": lambda: step_loops[True, True](gen.dp_step, CODE, y0, T_END, kk, r, a, t_first),
        "dp_step, pointer": lambda: step_loops[True, False](gen.dp_step, CODE, y0, T_END, kk, r, a, t_first),
        "dp_step, direct": lambda: step_loops[False, False](gen.dp_step, CODE, y0, T_END, kk, r, a, t_first),
        "scalar, _norm": lambda: scalar(CODE, y0, T_END, kk, r, a, t_first, True),
        "scalar": lambda: scalar(CODE, y0, T_END, kk, r, a, t_first, False),
    }
    return full_runs, alone_runs


def _same_steps(runs: dict, groups: list[list[str]], kn) -> dict:
    """Each group of ``runs`` takes the same steps to the same states, to the bit (else their
    per-step costs would not compare): checked once; each run's (accepted, rejected) steps."""
    out, points, ends = {}, {}, {}
    for name, fn in runs.items():
        res = fn()
        if len(res) == 5:  # a kernel's (T, Y, stats, status, t): every output point
            points[name] = np.concatenate([res[0], res[1].ravel()])
            ends[name] = res[1][-1]
            out[name] = (int(res[2][kn.S_STEPS]), int(res[2][kn.S_REJECTED]))
        else:  # a hand-written one's (y at the end, accepted, rejected): no output points
            ends[name], out[name] = res[0], (res[1], res[2])
    for group in groups:
        kernels = [points[n] for n in group if n in points]
        assert all(np.array_equal(f, kernels[0]) for f in kernels), group
        assert all(np.array_equal(ends[n], ends[group[0]]) for n in group), (group, [ends[n] for n in group])
        assert len({out[n] for n in group}) == 1, (group, [out[n] for n in group])
    return out


def interleaved_rounds(runs: dict, rounds: int) -> dict:
    """Each run's thread CPU seconds in each of ``rounds`` rounds, the order rotated each round."""
    names = list(runs)
    times: dict[str, list[float]] = {n: [] for n in names}
    for k in range(rounds):
        for n in names[k % len(names):] + names[:k % len(names)]:
            t0 = time.thread_time()
            runs[n]()
            times[n].append(time.thread_time() - t0)
    return times


if __name__ == "__main__":
    sys.exit(main())

"""How far the compiled back end could go on the 30 s oscillator: its whole call, its kernel, and
a lower bound of any run that takes the same steps, against scipy's default and ngspice's
``balanced`` preset, warm, in one process, in interleaved rounds.

The run is the speed target's point: initial model, Q_in 4 SLPM, b 20 N s/mm, closed start,
``auto`` at rtol 1e-5, atol 1e-7 (the loosest decade whose error is <= 1e-4, see
``compiled_speed.md``). The bound is the cost of its steps alone: each round replays the run's
own steps (every interval between two of its output points, from the state it kept there, on the
valve branch it was on) through the circuit's generated Dormand-Prince step (``dp_step``) and
through its Jacobian and Rodas4 step (``jac`` then ``rodas_step``), in compiled loops with nothing
else inside them (the first stage of each step is computed before the timer starts, as the real
run gets it free from the step before). The bound charges each of the run's accepted
Dormand-Prince steps and each of its rejected steps one ``dp_step``, and each accepted Rodas4
step one ``jac`` and one ``rodas_step`` (a rejected Rodas4 step costs more than a ``dp_step``,
so the bound is below any run of these steps): no step control, no event or turning-point
search, no output, no Python call around it.

    python3 docs/benchmarks/speed_bound.py --rounds 15
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def branch_codes(p, y):
    """The single valve's branch code (0 closed, 1 open) at each output point (rows of y, the
    kernel's states) and on the interval after it: the start's, switched at each event point (an
    output point with the dome exactly on x_open: the kernel puts it there)."""
    import numpy as np

    events = y[:, p.sw_idx[0]] == p.sw_xo[0]
    return ((np.cumsum(events) % 2) ^ p.code0).astype(np.int64)


def replays(p, t, y):
    """Compiled loops that replay the run's steps (output points t, y of the kernel) through the generated
    ``dp_step`` and through ``jac`` + ``rodas_step``; returns (dp replay, rodas replay, the
    number of steps each replays), each replay a function of no arguments."""
    import numba as nb
    import numpy as np

    gen = p.module.generated
    kk = gen.derived(p.k)
    code = branch_codes(p, y)
    h = np.diff(t)
    keep = h > 0.0
    y0, code, h = np.ascontiguousarray(y[:-1][keep]), np.ascontiguousarray(code[:-1][keep]), h[keep]
    field_at, dp_step, jac, rodas_step = gen.field_at, gen.dp_step, gen.jac, gen.rodas_step
    n = y0.shape[1]
    k0 = np.empty_like(y0)
    for i in range(y0.shape[0]):
        k0[i] = field_at(code[i], *y0[i], kk)

    @nb.njit(cache=False, error_model="numpy")
    def dp_loop(y0, k0, code, h, kk):
        K = np.zeros((7, n))
        U = np.zeros((7, 0))
        ynew = np.zeros(n)
        ytmp = np.zeros(n)
        s = 0.0
        for i in range(y0.shape[0]):
            for j in range(n):
                K[0, j] = k0[i, j]
            s += dp_step(code[i], h[i], y0[i], K, U, kk, ynew, ytmp, 1e-5, 1e-7)
        return s

    @nb.njit(cache=False, error_model="numpy")
    def rodas_loop(y0, k0, code, h, kk):
        J = np.zeros((n, n))
        U = np.zeros((7, 0))
        u = np.zeros(0)
        T = np.zeros(n)  # df/dt: the oscillator has no inputs
        ynew = np.zeros(n)
        fnew = np.zeros(n)
        err = np.zeros(n)
        C = np.zeros((3, n))
        s = 0.0
        for i in range(y0.shape[0]):
            jac(code[i], 0.0, y0[i], u, kk, J)
            rodas_step(code[i], h[i], y0[i], k0[i], T, J, U, kk, ynew, fnew, err, C)
            s += err[0]
        return s

    args = (y0, k0, code, h, kk)
    dp_loop(*args)
    rodas_loop(*args)
    return (lambda: dp_loop(*args)), (lambda: rodas_loop(*args)), y0.shape[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--out-json", default=str(HERE / "speed_bound.json"))
    ap.add_argument("--out-md", default=str(HERE / "speed_bound.md"))
    args = ap.parse_args(argv)
    from analog.backends.compiled.backend import prepare, run_kernel
    from analog.backends.presets import solver_preset
    from analog.backends.settings import CompiledSettings, ScipySettings
    from analog.backends.simulate import simulate_valve
    from analog.circuit.single_valve import single_valve_circuit
    from compare import cases as cs
    from compare.errors import errors, headline
    from compare.reference import reference

    case = cs.oscillator(30.0)
    settings = CompiledSettings(rtol=1e-5, atol=1e-7)
    ref = reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)
    run = simulate_valve(case.system, case.start, 30.0, "compiled", settings={"compiled": settings}).raise_for_status()
    error = headline(
        errors(run, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s), ref.features.mode
    )
    stats = run.stats
    p = prepare(single_valve_circuit(case.system, case.start))
    t, y = run_kernel(p, 30.0, settings)[:2]
    dp_replay, rodas_replay, replayed = replays(p, t, y.T)  # the kernel run keeps y as states x points
    dp_tries = stats["dopri5_steps"] + stats["rejected"]
    rodas_steps = stats["rosenbrock_steps"]
    calls = {
        "compiled rtol 1e-5 (whole call)": lambda: simulate_valve(
            case.system, case.start, 30.0, "compiled", settings={"compiled": settings}
        ),
        "scipy default": lambda: simulate_valve(
            case.system, case.start, 30.0, "scipy", settings={"scipy": ScipySettings()}
        ),
        "spice balanced": lambda: simulate_valve(
            case.system, case.start, 30.0, "spice", settings={"spice": solver_preset("balanced").settings["spice"]}
        ),
        "replay: dp_step": dp_replay,
        "replay: jac + rodas_step": rodas_replay,
    }
    for fn in calls.values():
        fn()
    names = list(calls)
    times = {n: [] for n in names}
    kernel = []
    load = [os.getloadavg()[0]]
    for k in range(args.rounds):
        for n in names[k % len(names) :] + names[: k % len(names)]:
            t0 = time.perf_counter()
            out = calls[n]()
            times[n].append(time.perf_counter() - t0)
            if n.startswith("compiled"):
                kernel.append(out.raise_for_status().stats["kernel_s"])
    load.append(os.getloadavg()[0])
    # per round: the bound from that round's replays, and each ratio within the round
    bound = [
        dp_tries * a / replayed + rodas_steps * b / replayed
        for a, b in zip(times["replay: dp_step"], times["replay: jac + rodas_step"])
    ]
    whole = times["compiled rtol 1e-5 (whole call)"]
    ratios = {}
    for other in ("scipy default", "spice balanced"):
        ratios[f"{other} / compiled whole call"] = statistics.median(o / w for o, w in zip(times[other], whole))
        ratios[f"{other} / compiled kernel"] = statistics.median(o / w for o, w in zip(times[other], kernel))
        ratios[f"{other} / bound of the steps"] = statistics.median(o / w for o, w in zip(times[other], bound))
    spice = times["spice balanced"]
    budget = statistics.median(s / 100.0 - b for s, b in zip(spice, bound))
    rest = statistics.median(w - b for w, b in zip(whole, bound))
    python = statistics.median(w - k for w, k in zip(whole, kernel))
    beyond = statistics.median(k - b for k, b in zip(kernel, bound))
    med = {n: statistics.median(v) for n, v in times.items()}
    med["compiled kernel (its kernel_s)"] = statistics.median(kernel)
    med["bound of the steps"] = statistics.median(bound)
    report = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "nproc": os.cpu_count(),
        "rounds": args.rounds,
        "command": "python3 docs/benchmarks/speed_bound.py " + " ".join(argv or sys.argv[1:]),
        "load_avg_1min": load,
        "error": error,
        "stats": {k: v for k, v in stats.items() if k != "method"},
        "replayed_intervals": replayed,
        "dp_tries": dp_tries,
        "rodas_steps": rodas_steps,
        "median_s": med,
        "ratios": ratios,
        "budget_beside_steps_at_100x_spice_s": budget,
        "rest_now_s": rest,
        "python_side_s": python,
        "kernel_beyond_steps_s": beyond,
        "times_s": times,
        "kernel_s": kernel,
        "bound_s": bound,
    }
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# The compiled back end against a bound of its own steps (30 s oscillator, rtol 1e-5)",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} interleaved rounds after a warm-up, "
        f"one process; load (1 min) {load[0]:.1f} before, {load[1]:.1f} after",
        f"- The run: error {error:.1e} (period, peaks); {stats['steps']} steps ({stats['dopri5_steps']} "
        f"Dormand-Prince, {rodas_steps} Rodas4) and {stats['rejected']} rejected, {stats['events']} events, "
        f"{stats['nfev']} field evaluations. The bound charges {dp_tries} `dp_step` and {rodas_steps} "
        f"`jac` + `rodas_step`, at the cost per step of replaying the run's {replayed} output intervals.",
        "",
        "| what | median [ms] |",
        "|---|---:|",
    ]
    lines += [f"| {n} | {v * 1e3:.3f} |" for n, v in med.items()]
    lines += ["", "| ratio (median of per-round ratios) | value |", "|---|---:|"]
    lines += [f"| {k} | {v:.0f}x |" for k, v in ratios.items()]
    lines += [
        "",
        f"At 100x ngspice's `balanced`, a call could take {med['spice balanced'] * 10:.3f} ms; beside the "
        f"bound of its steps that leaves **{budget * 1e3:.3f} ms** (median of per-round differences) for the "
        f"step control, the event and turning-point searches, the output and the Python call, which take "
        f"{rest * 1e3:.3f} ms now; of that, the whole call less its kernel's own time (in Python: the circuit, "
        f"its preparation, the kernel's arguments, the traces and the result) is {python * 1e3:.3f} ms, the "
        f"kernel beyond its steps {beyond * 1e3:.3f} ms (each a median of per-round differences). These rounds "
        "interleave the compiled call with ngspice's and scipy's, which leave its caches cold: "
        "`call_parts.md` times it in a loop of compiled calls alone.",
    ]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

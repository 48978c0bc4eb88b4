"""The compiled Rodas4 step generated per circuit on scalars (``codegen._rodas_step``) against the
kernel's step on arrays before it (``_rodas_step`` with ``_lu`` and ``_lusolve``: the Jacobian,
the LU and six solves on n x n arrays, six field calls through a function pointer a step), warm,
in one process.

The same generated module serves both kernels (its ``rhs``, ``dp_step``, ``jac`` and
``derived``; the kernel before does not take ``rodas_step``): ``kernel before`` is ``kernel.py``
at ``--before`` (the revision before the generated Rodas4 step), ``kernel now`` this checkout's.
Runs (every pair checked to give the same output points to the bit, else their times would not
compare):

- the 30 s oscillator's valve (initial model, Q_in 4 SLPM, b 20 N s/mm, 2 states, closed start)
  at rtol 1e-4 and 1e-5 (atol rtol / 100), by ``rodas4`` and by ``auto`` (Dormand-Prince and
  Rodas4 switched by cost: the Dormand-Prince steps are the same code in both kernels);
- the sequencer scene (5 states, 2 valves) at its own tolerances (rtol 1e-8, atol 1e-10) by
  ``rodas4``, and at rtol 1e-5 (atol 1e-7) by ``auto``, which switches to Rodas4 there.

Each call is timed by the thread's CPU time (``time.thread_time``: other processes' load does not
enter it), rounds interleaved (the order rotated each round); the ratio is the median of the
per-round ratios now / before. What a new circuit structure pays to compile the step:
``structure_compile.py`` (``--base`` a checkout before it).

    python3 docs/benchmarks/rodas_stepper.py --rounds 21
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def cases():
    """(name, circuit, duration s, rtol, atol, methods) of the runs."""
    from analog.circuit.single_valve import single_valve_circuit
    from analog.scenes.scene import load_scene
    from compare import cases as cs

    case = cs.oscillator(30.0)
    valve = single_valve_circuit(case.system, case.start)
    scene = load_scene("sequencer")
    s = scene.settings_of("compiled")
    return [
        ("oscillator", valve, 30.0, 1e-4, 1e-6, ("rodas4", "auto")),
        ("oscillator", valve, 30.0, 1e-5, 1e-7, ("rodas4", "auto")),
        ("sequencer", scene.circuit, scene.duration_s, s.rtol, s.atol, ("rodas4",)),
        ("sequencer", scene.circuit, scene.duration_s, 1e-5, 1e-7, ("auto",)),
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--before", default="bd346a7", help="the revision of the kernel before the generated Rodas4 step")
    ap.add_argument("--out-json", default=str(HERE / "rodas_stepper.json"))
    ap.add_argument("--out-md", default=str(HERE / "rodas_stepper.md"))
    args = ap.parse_args(argv)
    from analog.backends.compiled import kernel as kn
    from analog.backends.compiled.backend import kernel_args, prepare
    from analog.backends.compiled.records import KernelStats
    from analog.backends.settings import CompiledSettings
    from scalar_stepper import before_kernel, interleaved_rounds  # this folder's: kernel.py at a revision, compiled

    old = before_kernel(args.before)
    control = np.zeros(1, np.int64)
    report: dict = {"tables": {}}
    lines: list[str] = []
    for name, circuit, duration, rtol, atol, methods in cases():
        p = prepare(circuit)
        gen = p.module.generated
        settings = CompiledSettings(rtol=rtol, atol=atol)
        run = kernel_args(p, duration, settings, control)
        runs = {}
        for method in methods:
            scheme = kn.AUTO if method == "auto" else 1
            runs[f"kernel before, {method}"] = lambda s=scheme: old.integrate_stiff(
                gen.rhs, gen.dp_step, gen.jac, gen.derived, *run, s
            )
            runs[f"kernel now, {method}"] = lambda s=scheme: p.module.integrate_stiff(*run, s)
        counts = _same_points(runs, methods, KernelStats)
        load0 = os.getloadavg()[0]
        times = interleaved_rounds(runs, args.rounds)
        load1 = os.getloadavg()[0]
        med = {n: statistics.median(v) for n, v in times.items()}
        ratio = {
            m: statistics.median([a / b for a, b in zip(times[f"kernel now, {m}"], times[f"kernel before, {m}"])])
            for m in methods
        }
        title = f"{name}, {len(p.ode.y0)} states, rtol {rtol:g} (atol {atol:g})"
        report["tables"][title] = {
            "counts": {n: c._asdict() for n, c in counts.items()},
            "median_cpu_s": med,
            "ratio_now_to_before": ratio,
            "times_s": times,
            "load": [load0, load1],
        }
        lines += [
            f"## {title}",
            "",
            f"Load (1 min) {load0:.1f} before, {load1:.1f} after.",
            "",
            "| run | steps (accepted + rejected) | of them Rodas4 | median thread CPU [ms] | per step [ns] "
            "| median ratio now / before |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for n in runs:
            c, method = counts[n], n.split(", ")[1]
            shown = f"{ratio[method]:.2f}" if n.startswith("kernel now") else "1.00"
            lines.append(
                f"| {n} | {c.steps} + {c.rejected} | {c.rosenbrock_steps} | {med[n] * 1e3:.3f} | "
                f"{med[n] / (c.steps + c.rejected) * 1e9:.0f} | {shown} |"
            )
        lines.append("")
    report.update(
        {
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "nproc": os.cpu_count(),
            "rounds": args.rounds,
            "before": args.before,
            "command": " ".join(["python3 docs/benchmarks/rodas_stepper.py", *(argv or sys.argv[1:])]),
        }
    )
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    head = [
        "# The compiled Rodas4 step: generated on scalars against the arrays before",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} interleaved rounds after a warm-up, "
        f"one process; each call timed by its thread's CPU time; kernel before: `{args.before}`; "
        "every pair gives the same output points to the bit (checked)",
        "",
    ]
    Path(args.out_md).write_text("\n".join(head + lines))
    print("\n".join(head + lines))
    return 0


def _same_points(runs: dict, methods, stats_of) -> dict:
    """Each method's two kernels give the same output points and counts, to the bit (checked
    once); each run's counts (``records.KernelStats``)."""
    results = {n: fn() for n, fn in runs.items()}
    for m in methods:
        (t0, y0, s0, st0, _), (t1, y1, s1, st1, _) = results[f"kernel before, {m}"], results[f"kernel now, {m}"]
        assert st0 == st1 == 0, (m, st0, st1)
        assert np.array_equal(t0, t1) and np.array_equal(y0, y1) and np.array_equal(s0, s1), m
    return {n: stats_of.from_array(r[2]) for n, r in results.items()}


if __name__ == "__main__":
    sys.exit(main())

"""The single valve's generated Jacobian with its rational powers (x^(3/2), x^(5/4)) written as
``pow``, as the printer wrote them before, and as products with square roots, as it writes them
now (``codegen.KernelPrinter``).

The oscillator's module (initial model, Q_in 4 SLPM, b 20 N s/mm) is rendered twice: as the
package renders it, and with the printer's rational branch switched off for the duration of the
rendering (powers other than +-1/2 and +-1/4 go to sympy's ``**``). Each ``jac`` is compiled
with the generated module's flags and called 750 times (a Rodas4 run's worth) in a compiled loop
on 750 states of the 30 s run (rtol 1e-5), on the valve branch each was on, and on each branch
alone; rounds interleaved, the order swapped each round; medians, and medians of per-round
ratios now / before.

    python3 docs/benchmarks/jacobian_powers.py --rounds 41
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


@contextlib.contextmanager
def printer_before():
    """``KernelPrinter`` writing only the powers it wrote before (integers, +-1/2, +-1/4) its own way."""
    import sympy as sp

    from analog.backends.compiled import codegen

    now = codegen.KernelPrinter._print_Pow

    def before(self, expr, rational=False):
        e = expr.exp
        if (
            (e.is_Integer and 1 <= abs(int(e)) <= 4)
            or e in (sp.Rational(1, 2), sp.Rational(1, 4))
            or -e
            in (
                sp.Rational(1, 2),
                sp.Rational(1, 4),
            )
        ):
            return now(self, expr, rational)
        return codegen.PythonCodePrinter._print_Pow(self, expr, rational)

    codegen.KernelPrinter._print_Pow = before
    try:
        yield
    finally:
        codegen.KernelPrinter._print_Pow = now


def jac_text(source: str) -> str:
    """The text of ``jac`` in a generated module's source."""
    i = source.index("def jac(")
    return source[i : source.index("\n\n\n", i)]


def jacobian(text: str):
    """``jac`` from its text, compiled as the generated module compiles it."""
    import numba as nb
    import numpy as np

    scope = {"math": math, "np": np, "nb": nb}
    exec(text, scope)
    return nb.njit(nogil=True, error_model="numpy", _nrt=False)(scope["jac"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=41)
    ap.add_argument("--out-json", default=str(HERE / "jacobian_powers.json"))
    ap.add_argument("--out-md", default=str(HERE / "jacobian_powers.md"))
    args = ap.parse_args(argv)
    import numba as nb
    import numpy as np

    from analog.backends.compiled import codegen
    from analog.backends.compiled.backend import prepare, run_kernel
    from analog.backends.ode.assemble import assemble
    from analog.backends.settings import CompiledSettings
    from analog.circuit.single_valve import single_valve_circuit
    from compare import cases as cs
    from speed_bound import branch_codes  # its neighbour in docs/benchmarks

    case = cs.oscillator(30.0)
    circuit = single_valve_circuit(case.system, case.start)
    ode = assemble(circuit)
    now_src = codegen.module_source(ode)
    with printer_before():
        before_src = codegen.module_source(ode)
    texts = {"before": jac_text(before_src), "now": jac_text(now_src)}
    pows = {k: v.count("**") for k, v in texts.items()}
    p = prepare(circuit)
    kk = p.module.generated.derived(p.k)
    t, y = run_kernel(p, 30.0, CompiledSettings(rtol=1e-5, atol=1e-7))[:2]
    states = np.ascontiguousarray(y.T)
    codes = branch_codes(p, states)
    pick = np.linspace(0, len(states) - 2, 750).astype(np.int64)
    n = states.shape[1]
    sets = {"the run's branches": (states[pick], codes[pick])}
    for c, label in ((0, "closed branch"), (1, "open branch")):
        at = np.flatnonzero(codes[:-1] == c)
        at = at[np.linspace(0, len(at) - 1, 750).astype(np.int64)]
        sets[label] = (np.ascontiguousarray(states[at]), np.full(750, c, np.int64))

    def loop(jac):
        @nb.njit(error_model="numpy")
        def calls(Y, C, kk):
            J = np.zeros((n, n))
            u = np.zeros(0)
            s = 0.0
            for i in range(Y.shape[0]):
                jac(C[i], 0.0, Y[i], u, kk, J)
                for a in range(n):
                    for b in range(n):
                        s += J[a, b]
            return s

        return calls

    loops = {k: loop(jacobian(text)) for k, text in texts.items()}
    agree = {}
    for label, (Y, C) in sets.items():
        a, b = loops["before"](Y, C, kk), loops["now"](Y, C, kk)
        agree[label] = abs(a - b) / abs(a)
    times = {(label, k): [] for label in sets for k in loops}
    for r in range(args.rounds):
        for label, (Y, C) in sets.items():
            for k in ("before", "now") if r % 2 == 0 else ("now", "before"):
                t0 = time.perf_counter()
                loops[k](Y, C, kk)
                times[(label, k)].append(time.perf_counter() - t0)
    rows = []
    for label in sets:
        b, w = times[(label, "before")], times[(label, "now")]
        rows.append(
            {
                "states": label,
                "before_us": 1e6 * statistics.median(b),
                "now_us": 1e6 * statistics.median(w),
                "ratio": statistics.median(x / y for x, y in zip(w, b)),
                "relative_difference": agree[label],
            }
        )
    report = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "nproc": os.cpu_count(),
        "rounds": args.rounds,
        "load_avg_1min": os.getloadavg()[0],
        "command": "python3 docs/benchmarks/jacobian_powers.py " + " ".join(argv or sys.argv[1:]),
        "pow_in_jac": pows,
        "rows": rows,
        "jac_before": texts["before"],
        "jac_now": texts["now"],
    }
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# The single valve's Jacobian: rational powers as pow, and as square roots",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; load (1 min) {report['load_avg_1min']:.1f}; "
        f"{args.rounds} interleaved rounds, one process",
        f"- `**` in the generated `jac`: before {pows['before']}, now {pows['now']}",
        "",
        "| 750 calls on | before [us] | now [us] | now / before (median of per-round ratios) | "
        "sum of J, relative difference |",
        "|---|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {r['states']} | {r['before_us']:.1f} | {r['now_us']:.1f} | {r['ratio']:.2f} | "
        f"{r['relative_difference']:.1e} |"
        for r in rows
    ]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

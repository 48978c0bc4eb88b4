"""What a new circuit structure compiles, function by function: the generated ``rhs``,
``dp_step`` (with the ``field_at`` it calls), ``derived``, ``jac`` and ``rodas_step`` (where the
checkout has one) of a few built-in scenes
and the 30 s oscillator's valve, each compiled for the kernel's signature in a fresh process
with an empty compile cache (the integrators are not compiled: they are once per installation).
CPU time of the process (``time.process_time``) around each compile, after a warm-up compile
of a trivial function (numba's own first-use cost). ``chainN``: N valves in a row between
chambers, fed 4 SLPM (6 is the most the compiled back end takes: 2^6 branch combinations).

    python3 docs/benchmarks/structure_compile.py
    python3 docs/benchmarks/structure_compile.py --base /tmp/base-tree --circuits valve,sequencer

``--base DIR``: the same children on another checkout too (``PYTHONPATH``), each circuit's two
in turn; ``--circuits``: a comma-separated subset of ``SCENES``; ``--rodas-states N``: the Rodas4
step generated on scalars up to N states instead of the kernel's ``RODAS_SCALAR_STATES`` (above
it the generated ``rodas_step`` is a stub the kernel never calls): what it would cost there.

    python3 docs/benchmarks/structure_compile.py --circuits chain3,chain4 --rodas-states 9 \
        --out-md docs/benchmarks/structure_compile_large.md --out-json docs/benchmarks/structure_compile_large.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

ONE = """
import json, sys, time
import numba as nb
nb.njit(lambda x: x + 1.0)(1.0)  # numba's first compile, apart
from analog.backends.compiled import kernel
from analog.backends.compiled.backend import prepare
name = sys.argv[1]
if len(sys.argv) > 2:  # the Rodas4 step generated on scalars up to this many states (what it would cost)
    kernel.RODAS_SCALAR_STATES = int(sys.argv[2])
if name == "valve":
    from analog.circuit.single_valve import single_valve_circuit
    from compare import cases as cs
    case = cs.oscillator(30.0)
    circuit = single_valve_circuit(case.system, case.start)
elif name.startswith("chain"):  # the largest circuit the back end takes: valves in a row
    from analog.circuit import Chamber, Circuit, FlowSource, Profile, Valve
    from analog.model.params import preset
    v, nv = preset("initial"), int(name[5:])
    elements = [FlowSource("in", "n0", Profile.constant(4.0))]
    for i in range(nv):
        elements += [Chamber(f"c{i}", f"n{i}", 0.06), Valve(f"v{i}", f"n{i}", f"n{i + 1}", v)]
    circuit = Circuit(tuple(elements + [Chamber("clast", f"n{nv}", 0.06)]))
else:
    from analog.scenes.scene import load_scene
    circuit = load_scene(name).circuit
p = prepare(circuit)  # the LU modules (where the checkout has them) are in the cache: LU_FIRST
g = p.module.generated
out = {"states": len(p.ode.y0), "valves": len(p.ode.valve_names), "inputs": len(p.ode.inputs)}
functions = [(g.rhs, kernel.RHS), (g.dp_step, kernel.STEP), (g.derived, kernel.DERIVED), (g.jac, kernel.JAC)]
if hasattr(g, "rodas_step"):  # a checkout before the generated Rodas4 step has none
    functions.append((g.rodas_step, kernel.RODAS))
for fn, ty in functions:
    t0 = time.process_time()
    fn.get_compile_result(ty.signature)
    out[fn.__name__] = time.process_time() - t0
print(json.dumps(out))
"""

#: the LU and solve on scalars for each state count, compiled into the child's cache by a process
#: of their own first (as the precompile does once per installation): the timed child loads them,
#: with the same warm-up of numba as a checkout before them
LU_FIRST = """
import sys
from analog.backends.compiled import kernel
if len(sys.argv) > 1:
    kernel.RODAS_SCALAR_STATES = int(sys.argv[1])
try:
    from analog.backends.compiled import scalar_lu
except ImportError:  # a checkout before them writes the LU into each structure's module
    sys.exit(0)
scalar_lu.compile_all(kernel.RODAS_SCALAR_STATES)
"""

SCENES = ("valve", "pinch-damping", "pinch-tube", "sequencer", "chain3", "chain6")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-json", default=str(HERE / "structure_compile.json"))
    ap.add_argument("--out-md", default=str(HERE / "structure_compile.md"))
    ap.add_argument("--base", help="another checkout, measured beside this one")
    ap.add_argument("--circuits", default=",".join(SCENES), help="comma-separated, of " + ",".join(SCENES) + " or chainN")
    ap.add_argument("--rodas-states", type=int, help="generate the Rodas4 step on scalars up to this many states")
    args = ap.parse_args(argv)
    load = [os.getloadavg()[0]]
    trees = {"": str(HERE.parents[1])} | ({"base ": str(Path(args.base).resolve())} if args.base else {})
    rows = {}
    for name in args.circuits.split(","):
        for label, tree in trees.items():
            with tempfile.TemporaryDirectory() as tmp:
                env = {**os.environ, "SOFTVALVE_CACHE_DIR": tmp, "PYTHONPATH": tree}
                extra = [] if args.rodas_states is None else [str(args.rodas_states)]
                subprocess.run([sys.executable, "-c", LU_FIRST, *extra], env=env, check=True, cwd=tree)
                run = subprocess.run(
                    [sys.executable, "-c", ONE, name, *extra], env=env, check=True, capture_output=True, text=True, cwd=tree
                )
                rows[label + name] = json.loads(run.stdout.strip().splitlines()[-1])
    load.append(os.getloadavg()[0])
    report = {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"), "nproc": os.cpu_count(),
              "command": " ".join(["python3 docs/benchmarks/structure_compile.py", *(argv or sys.argv[1:])]),
              "load_avg_1min": load, "rows": rows}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# A new circuit structure's compile, function by function", "",
             f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; cores: {report['nproc']}; one fresh process and empty cache a circuit; "
             f"load (1 min) {load[0]:.1f} before, {load[1]:.1f} after", "",
             "| circuit | states, valves, inputs | rhs [CPU s] | dp_step [CPU s] | derived [CPU s] | jac [CPU s] "
             "| rodas_step [CPU s] | a Dormand-Prince run's (rhs + dp_step + derived) | a stiff or auto run's (all) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name, r in rows.items():
        rodas = f"{r['rodas_step']:.2f}" if "rodas_step" in r else "-"
        every = r["rhs"] + r["dp_step"] + r["derived"] + r["jac"] + r.get("rodas_step", 0.0)
        lines.append(f"| {name} | {r['states']}, {r['valves']}, {r['inputs']} | {r['rhs']:.2f} | {r['dp_step']:.2f} | "
                     f"{r['derived']:.2f} | {r['jac']:.2f} | {rodas} | {r['rhs'] + r['dp_step'] + r['derived']:.2f} | "
                     f"{every:.2f} |")
    if args.rodas_states is not None:
        lines += ["", f"The Rodas4 step generated on scalars up to {args.rodas_states} states (`--rodas-states`)."]
    lines += ["", "A Dormand-Prince run compiles rhs, dp_step and derived; a run by a Rosenbrock method compiles them "
              "all (the integrators take every one), and so does an auto run (the default) that reaches a Rodas4 "
              "probe; one that does not runs on the kernel's stand-ins for jac and rodas_step. The field itself "
              "(field_at) compiles with the first of rhs and dp_step that calls it; rodas_step calls it too. "
              "The LU and solve on scalars that rodas_step calls (`scalar_lu`, one module per state count) "
              "compile once per installation, in the precompile: here in a process of their own before each "
              "child, which loads them (in rodas_step's time) with the same warm-up of numba as a checkout "
              "before them, which writes them into each structure's module (in its rodas_step)."]
    if args.base:
        lines += ["", f"`base`: the checkout `{args.base}`, each circuit's two compiles one after the other."]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

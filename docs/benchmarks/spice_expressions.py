"""ngspice on netlists from the old expression printer against the new one (simplest form:
subtraction, folded divisions, no redundant parentheses, the spring's root shared), and the
fourth root of the orifice law in each of its equivalent forms, and a ``.func`` for a common
subexpression.

Cases, each at the same settings for every netlist: the single valve, initial model (Q_in 4 SLPM,
b 20 N s/mm, closed start: the oscillator) and modified model (Q_in 15, b 20, closed start: the
oscillation with the jumps at x_open), 30 s at the ``balanced`` preset; and the ``sequencer``
scene at its own settings. "old" is the netlist the package at commit ``OLD`` writes
(``git archive`` into a temporary folder, asked in a subprocess), "new" this checkout's. The
root forms ``pow`` / ``^`` / ``**`` are this checkout's printer with ``render.QUARTER_ROOT`` set to
that form (the initial model only: the modified model's flow law is the same text); "func" the
new modified-model netlist with its shifted position written as a ``.func`` call (``func_netlist``).

Every text runs in this process's ngspice (``NgspiceSession.run``), timed with ``perf_counter``
and ``process_time`` (ngspice's thread included), with ngspice's own "Total analysis time".
Rounds are interleaved, their order rotated each round; a ratio is the median of per-round
ratios old/new (or form/new) within the round, so that load shared by both cancels. Errors at
the same settings: the single valve's worst of period and peaks against a DOP853 reference
(rtol 1e-13) over the second half (compare/errors.py); the scene's worst relative difference
of its check metrics (period, peaks or end state, first opening) against scipy at the scene's
settings (``studies.equivalence.compare_scene``).

    PYTHONPATH=. python3 docs/benchmarks/spice_expressions.py --rounds 9     # from the checkout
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
REPO = HERE.parents[1]
OLD = "cfb8fa3"
SCENE = "sequencer"
#: equivalent texts of u^(1/4) (``{}`` is u), the printer's ``QUARTER_ROOT`` in the "new" netlist
ROOT_FORMS = {"pow": "pow({}, 0.25)", "^": "({})^0.25", "**": "({})**0.25"}

#: Source run in a package's folder (a subprocess) or in this process: ``case_netlists(scene)``,
#: case -> the netlist that package writes for it.
NETLISTS = """
from analog.backends.presets import solver_preset
from analog.backends.spice.netlist import netlist_body, with_measures
from analog.circuit.single_valve import single_valve_circuit
from analog.model.params import ValveSystem, preset
from analog.scenes.scene import load_scene
from analog.scenes.single_valve import start_state

def case_netlists(scene_name):
    out = {}
    settings = solver_preset("balanced").settings["spice"]
    for name, model, q_in in (("initial", "initial", 4.0), ("modified", "modified", 15.0)):
        s = ValveSystem(preset(model, damping=20.0), q_in)
        c = single_valve_circuit(s, start_state(s, "closed"))
        out[name] = with_measures(netlist_body(c, 30.0, settings, c.default_saves()))
    scene = load_scene(scene_name)
    c = scene.circuit
    out["scene"] = with_measures(netlist_body(c, scene.duration_s, scene.settings_of("spice"),
                                              c.check_saves(scene.saves)))
    return out
"""


def netlists(folder: Path) -> dict[str, str]:
    """Case -> netlist text of the package in ``folder``."""
    code = NETLISTS + "\nimport json, sys\nsys.stdout.write(json.dumps(case_netlists(sys.argv[1])))\n"
    out = subprocess.run([sys.executable, "-c", code, SCENE], cwd=folder, check=True, capture_output=True,
                         text=True, env={**os.environ, "PYTHONPATH": str(folder)}).stdout
    return json.loads(out)


def old_netlists(commit: str) -> dict[str, str]:
    """Case -> the netlist the package at ``commit`` writes."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", commit, "analog"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        return netlists(Path(tmp))


def root_form_netlist(form: str) -> str:
    """The initial-model netlist of this checkout with the fourth root written as ``form``."""
    from analog.backends.spice import library, render
    saved = render.QUARTER_ROOT
    try:
        render.QUARTER_ROOT = form
        library.controlled_valve_subcircuit.cache_clear()
        library.library_subcircuits.cache_clear()
        return netlists_here()["initial"]
    finally:
        render.QUARTER_ROOT = saved
        library.controlled_valve_subcircuit.cache_clear()
        library.library_subcircuits.cache_clear()


def netlists_here() -> dict[str, str]:
    """Case -> this checkout's netlist, written in this process (so ``QUARTER_ROOT`` applies)."""
    ns: dict = {}
    exec(NETLISTS, ns)
    return ns["case_netlists"](SCENE)


def func_netlist(text: str) -> str:
    """``text`` (the modified model's netlist) with the open branch's shifted position
    (V(dome) - xshift), six times in its dome law, written as a call of a ``.func`` in the
    subcircuit: a hand-made variant, to measure whether ngspice shares a ``.func``'s work."""
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("Bdome "))
    assert lines[i].count("(V(dome) - xshift)") == 6, lines[i]
    lines[i:i + 1] = [".func shifted(u) {u - xshift}", lines[i].replace("(V(dome) - xshift)", "shifted(V(dome))")]
    return "\n".join(lines) + "\n"


def load_average() -> str:
    """The 1, 5 and 15 minute load averages of the machine (shared with other jobs)."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--out-json", default=str(HERE / "spice_expressions.json"))
    ap.add_argument("--out-md", default=str(HERE / "spice_expressions.md"))
    args = ap.parse_args(argv)
    from analog.backends.result import Run
    from analog.backends.spice.netlist import probes
    from analog.backends.spice.runner import NgspiceSession
    from analog.circuit.single_valve import single_valve_circuit
    from analog.scenes.run import run_scene
    from analog.scenes.scene import load_scene
    from analog.studies.equivalence import compare_scene
    from compare import cases as cs
    from compare.errors import errors, headline
    from compare.reference import reference

    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], check=True, capture_output=True,
                          text=True).stdout.strip()
    old, new = old_netlists(OLD), netlists_here()
    texts = {}
    for case in ("initial", "modified", "scene"):
        texts[f"old {case}"], texts[f"new {case}"] = old[case], new[case]
        assert old[case] != new[case], f"the old package wrote today's {case} netlist"
    for form, pattern in ROOT_FORMS.items():
        texts[f"{form} initial"] = root_form_netlist(pattern)
        assert texts[f"{form} initial"] != new["initial"], form
    texts["func modified"] = func_netlist(new["modified"])

    singles = {"initial": cs.oscillator(30.0), "modified": cs.coexistence_oscillation(30.0)}
    scene = load_scene(SCENE)
    circuits = {k: single_valve_circuit(c.system, c.start) for k, c in singles.items()}
    circuits["scene"] = scene.circuit
    saves = {k: c.check_saves(scene.saves if k == "scene" else None) for k, c in circuits.items()}
    vectors = {k: probes(c) for k, c in circuits.items()}
    refs = {k: reference(c.system, c.start, c.duration_s, c.t_from_s, c.t_to_s) for k, c in singles.items()}
    scipy_scene = run_scene(scene, ("scipy",))["scipy"]
    session = NgspiceSession.get()

    def case_of(name: str) -> str:
        return name.split()[1]

    def run(name: str):
        k = case_of(name)
        c = circuits[k]
        t0, c0 = time.perf_counter(), time.process_time()
        data, stats = session.run(texts[name], [vectors[k][s] for s in saves[k]])
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        valves = {v.name: (v.inlet, v.outlet) for v in c.valves}
        result = Run("spice", data["time"], {s: data[vectors[k][s]] for s in saves[k]}, wall, valves=valves)
        return result, wall, cpu, stats.analysis_s, stats.accepted_steps

    def error(name: str, result) -> float:
        k = case_of(name)
        if k != "scene":
            c = singles[k]
            return headline(errors(result, c.system.valve, refs[k].features, refs[k].dense, c.t_from_s, c.t_to_s),
                            refs[k].features.mode)
        rows = compare_scene(scene, {"spice": result, "scipy": scipy_scene})
        assert all(r["ok"] for r in rows if r["metric"] == "mode"), "a mode differs from scipy's"
        return max(abs(float(r["diff"])) / max(abs(float(r["b"])), 1e-12) for r in rows if r["metric"] != "mode")

    err, steps = {}, {}
    for name in texts:   # warm-up, and the error of each
        result, _, _, _, steps[name] = run(name)
        err[name] = error(name, result)
    names = list(texts)
    wall = {n: [] for n in names}
    cpu = {n: [] for n in names}
    analysis = {n: [] for n in names}
    loads = [load_average()]
    for k in range(args.rounds):
        for n in names[k % len(names):] + names[:k % len(names)]:
            _, w, c, a, _ = run(n)
            wall[n].append(w)
            cpu[n].append(c)
            analysis[n].append(a)
        loads.append(load_average())

    def ratio(times, slow, fast):
        per_round = [b / a for a, b in zip(times[fast], times[slow])]
        return {"median": statistics.median(per_round), "min": min(per_round), "max": max(per_round)}

    pairs = [(f"old {k}", f"new {k}") for k in ("initial", "modified", "scene")]
    pairs += [(f"{form} initial", "new initial") for form in ROOT_FORMS] + [("func modified", "new modified")]
    ratios = {f"{a} / {b}": {"wall": ratio(wall, a, b), "cpu": ratio(cpu, a, b), "analysis": ratio(analysis, a, b)}
              for a, b in pairs}
    med = {n: statistics.median(v) for n, v in wall.items()}
    med_cpu = {n: statistics.median(v) for n, v in cpu.items()}
    med_analysis = {n: statistics.median(v) for n, v in analysis.items()}
    report = {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rounds": args.rounds, "old": OLD, "new": head, "ngspice": session.version,
              "load_average_1_5_15": loads,
              "command": "PYTHONPATH=. python3 docs/benchmarks/spice_expressions.py " + " ".join(argv or sys.argv[1:]),
              "median_wall_s": med, "median_cpu_s": med_cpu, "median_analysis_s": med_analysis,
              "accepted_steps": steps, "error": err, "ratios": ratios, "wall_s": wall, "cpu_s": cpu,
              "analysis_s": analysis, "netlist_chars": {n: len(t) for n, t in texts.items()}}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# ngspice: the expression printer's old and new text", "",
             f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; cores: {report['nproc']}; ngspice {session.version}; "
             f"{args.rounds} interleaved rounds after a warm-up, one process",
             f"- Load average (1/5/15 min) before the rounds: {loads[0]}; after: {loads[-1]} (a shared machine: "
             "other jobs ran alongside)",
             f"- old: the netlists of commit {OLD}; new: the checkout's (HEAD {head}); pow, ^, **: the new printer "
             "with the orifice law's fourth root written in that form instead of sqrt(sqrt(u)); func: the new "
             "modified-model netlist with (V(dome) - xshift) written as a `.func` call (`func_netlist`)", "",
             "| netlist | median wall [ms] | median CPU [ms] | median ngspice analysis [ms] | accepted steps "
             "| error | netlist chars |", "|---|---:|---:|---:|---:|---:|---:|"]
    for n in names:
        lines.append(f"| {n} | {med[n] * 1e3:.1f} | {med_cpu[n] * 1e3:.1f} | {med_analysis[n] * 1e3:.1f} | "
                     f"{steps[n]} | {err[n]:.2e} | {len(texts[n])} |")

    def cell(r):
        return f"{r['median']:.3f}x ({r['min']:.2f}..{r['max']:.2f})"

    lines += ["", "Error: single valve, worst of period and peaks against DOP853 (rtol 1e-13) over the second half; "
              "scene, worst relative difference of its check metrics against scipy.", "",
              "Ratios: median of per-round ratios (range over rounds); above 1: the second is faster", "",
              "| pair | wall | CPU | ngspice analysis |", "|---|---:|---:|---:|"]
    lines += [f"| {p} | {cell(r['wall'])} | {cell(r['cpu'])} | {cell(r['analysis'])} |" for p, r in ratios.items()]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

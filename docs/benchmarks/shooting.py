"""Periodic orbits by shooting (``analysis/periodic_orbit.py``): wall time, period against long
transients, Floquet multipliers and their finite-difference error, on the sequencer scene, the
actuator oscillator, two valves in series and the paper's single valve.

What it measures, per circuit: ``periodic_orbit`` in process with the compile cache warm (one
call first, then the median of three timed calls: transient guess, Newton, multipliers,
timing); the period against (a) a long compiled transient (dopri5, rtol 1e-12, atol 1e-13),
its period the mean interval between the section valve's x_open openings (the kernel's events)
over the second half, and (b) for the single valve and the sequencer a scipy DOP853 transient
(rtol = atol = 1e-12) measured the same way; the single valve also against
``analysis/cycles.py`` (period and return-map multiplier) and the reference periods of the
task (DOP853, rtol 1e-13). Then, on the sequencer, the multipliers against the finite
differences' relative step, and the condition number of the single-shooting Jacobian.

    python3 docs/benchmarks/shooting.py      # writes shooting.json and shooting.md beside it
"""
from __future__ import annotations

import datetime
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))

from analog.analysis.cycles import principal_cycles  # noqa: E402
from analog.analysis.periodic_orbit import periodic_orbit  # noqa: E402
from analog.analysis.shooting import ShootingProblem, floquet  # noqa: E402
from analog.backends.compiled.backend import simulate_compiled  # noqa: E402
from analog.backends.ode.backend import simulate_ode  # noqa: E402
from analog.backends.settings import CompiledSettings, ScipySettings  # noqa: E402
from analog.circuit import Chamber, Circuit, FlowSource, Profile, Valve  # noqa: E402
from analog.circuit.single_valve import single_valve_circuit  # noqa: E402
from analog.model.params import InitialState, ValveSystem, preset  # noqa: E402
from analog.scenes.scene import load_scene  # noqa: E402

COMPILED_REF = CompiledSettings(rtol=1e-12, atol=1e-13, method="dopri5")
SCIPY_REF = ScipySettings(method="DOP853", rtol=1e-12, atol=1e-12)
#: the task's reference periods of the single valve (DOP853, rtol 1e-13), s
GIVEN = {("initial", 4.0): 1.1969773, ("modified", 15.0): 0.49460}


def _single(model, q, b=20.0):
    system = ValveSystem(preset(model, damping=b), q)
    return system, single_valve_circuit(system, InitialState.closed(system.valve))


def _series():
    v = preset("modified")
    return Circuit((FlowSource("qin", "c1", Profile.constant(10.0)), Chamber("c1", "c1", 0.06),
                    Valve("v1", "c1", "c2", v), Chamber("c2", "c2", 0.06), Valve("v2", "c2", "atm", v)))


def _transient_period(run, valve, x_open, duration_s, per_cycle):
    x, t = run.traces[f"x({valve})"], run.t_s
    i = np.flatnonzero((x[:-1] <= x_open) & (x[1:] > x_open))
    # linear between the samples: the compiled kernel's sample before is the event itself
    # (x = x_open exactly); scipy's segments end near, not on, it
    ups = t[i] + (x_open - x[i]) / (x[i + 1] - x[i]) * (t[i + 1] - t[i])
    ups = ups[ups > duration_s / 2]
    n = (len(ups) - 1) // per_cycle
    return float((ups[n * per_cycle] - ups[0]) / n), n


def case(name, circuit, transient_s, long_s, scipy_s=None, system=None):
    orbit = periodic_orbit(circuit, transient_s=transient_s)   # warm-up: compile cache, kernel thread
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        orbit = periodic_orbit(circuit, transient_s=transient_s)
        times.append(time.perf_counter() - t0)
    row = {"case": name, "status": orbit.status, "message": orbit.message, "warm_s": statistics.median(times),
           "period_s": orbit.period_s, "multipliers": [abs(z) for z in orbit.multipliers],
           "trivial_minus_1": abs(orbit.trivial_multiplier - 1), "fd_error": orbit.multiplier_error,
           "condition": orbit.condition, "newton": orbit.newton_iterations, "runs": orbit.kernel_runs,
           "steps": orbit.kernel_steps, "residual": orbit.residual}
    if orbit.status != "ok":
        return row
    sec = orbit.section
    per = orbit.timing.valves[[v.valve for v in orbit.timing.valves].index(sec.valve)].openings
    row["section"] = f"{sec.valve} at {sec.level_mm:.4g} mm, {per} opening(s) per period"
    row["timing"] = {v.valve: {"opens_at_s": v.opens_at_s, "open_for_s": v.open_for_s, "state": v.state}
                     for v in orbit.timing.valves}
    saves = [f"x({v.name})" for v in circuit.valves]
    t0 = time.perf_counter()
    run = simulate_compiled(circuit, long_s, COMPILED_REF, saves)
    p, n = _transient_period(run, sec.valve, sec.x_open_mm, long_s, per)
    row["compiled_ref"] = {"duration_s": long_s, "periods": n, "period_s": p, "rel": abs(orbit.period_s / p - 1),
                           "wall_s": time.perf_counter() - t0}
    if scipy_s:
        t0 = time.perf_counter()
        run = simulate_ode(circuit, scipy_s, SCIPY_REF, saves)
        p, n = _transient_period(run, sec.valve, sec.x_open_mm, scipy_s, per)
        row["scipy_ref"] = {"duration_s": scipy_s, "periods": n, "period_s": p, "rel": abs(orbit.period_s / p - 1),
                            "wall_s": time.perf_counter() - t0}
    if system is not None:
        ref = principal_cycles(system)[-1]
        row["cycles_py"] = {"period_s": ref.period_s, "rel": abs(orbit.period_s / ref.period_s - 1),
                            "multiplier": ref.multiplier,
                            "diff": abs(orbit.multipliers[0] - ref.multiplier)}
        key = (system.valve.piecewise and "modified" or "initial", system.q_in_slpm)
        if key in GIVEN and system.valve.damping == 20.0:
            row["given_period_s"] = GIVEN[key]
            row["given_rel"] = abs(orbit.period_s / GIVEN[key] - 1)
    row["orbit"] = orbit
    return row


def fd_sweep(circuit, transient_s):
    orbit = periodic_orbit(circuit, transient_s=transient_s)
    problem = ShootingProblem(circuit, transient_s)
    out = []
    for h in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        fl = floquet(problem, orbit.y0, orbit.period_s, rel_step=h)
        out.append({"rel_step": h, "leading": abs(fl.multipliers[0]), "second": abs(fl.multipliers[1]),
                    "trivial_minus_1": abs(fl.trivial - 1), "error": fl.error})
    return out


def main():
    print("running (several minutes; the scipy references are slow)", flush=True)
    seq, act = load_scene("sequencer"), load_scene("actuator-oscillator")
    rows = [case("sequencer scene", seq.circuit, seq.duration_s, 200.0, 40.0),
            case("actuator-oscillator scene", act.circuit, act.duration_s, 100.0),
            case("two modified valves in series, Q_in 10, from rest", _series(), 30.0, 100.0)]
    for model, q, b in (("initial", 4.0, 20.0), ("modified", 15.0, 20.0), ("initial", 15.0, 1000.0)):
        system, circuit = _single(model, q, b)
        rows.append(case(f"single valve, {model}, Q_in {q:g}, b {b:g}", circuit, 30.0, 100.0, 30.0, system))
    sweep = fd_sweep(seq.circuit, seq.duration_s)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True,
                            text=True).stdout.strip()
    head = [f"# Periodic orbits by shooting (analysis/periodic_orbit.py)", "",
            f"- Command: `python3 docs/benchmarks/shooting.py`; commit {commit}; "
            f"{datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}; 2 shared cores",
            "- warm: median of 3 in-process calls of `periodic_orbit` after one warm-up (compile cache warm): "
            "transient guess, Newton, multipliers (central differences at two steps), timing",
            "- compiled ref: dopri5 rtol 1e-12 transient, mean period between the section valve's openings "
            "(kernel events) over the second half; scipy ref: DOP853 rtol = atol = 1e-12, same measure", ""]
    lines = head + ["| case | status | warm s | period s | rel. to compiled ref | rel. to scipy ref | "
                    "nontrivial multipliers (abs) | trivial - 1 | FD error | cond J | Newton | runs | steps |",
                    "|---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['case']} | {r['status']}: {r['message']} |" + " |" * 11)
            continue
        sc = f"{r['scipy_ref']['rel']:.1e}" if "scipy_ref" in r else "-"
        lines.append(f"| {r['case']} | ok | {r['warm_s']:.2f} | {r['period_s']:.10f} | "
                     f"{r['compiled_ref']['rel']:.1e} | {sc} | "
                     f"{', '.join(f'{m:.4g}' for m in r['multipliers'])} | {r['trivial_minus_1']:.1e} | "
                     f"{r['fd_error']:.1e} | {r['condition']:.3g} | {r['newton']} | {r['runs']} | {r['steps']} |")
    lines += ["", "References in detail:", ""]
    for r in rows:
        if r["status"] != "ok":
            continue
        cr = r["compiled_ref"]
        lines.append(f"- {r['case']}: section {r['section']}; compiled ref {cr['period_s']:.10f} s over "
                     f"{cr['periods']} periods ({cr['wall_s']:.1f} s)" +
                     (f"; scipy ref {r['scipy_ref']['period_s']:.10f} s over {r['scipy_ref']['periods']} periods "
                      f"({r['scipy_ref']['wall_s']:.1f} s)" if "scipy_ref" in r else "") +
                     (f"; cycles.py period {r['cycles_py']['period_s']:.10f} s (rel {r['cycles_py']['rel']:.1e}), "
                      f"return-map multiplier {r['cycles_py']['multiplier']:.6g} (shooting's differs by "
                      f"{r['cycles_py']['diff']:.1e})" if "cycles_py" in r else "") +
                     (f"; the task's DOP853 rtol 1e-13 period {r['given_period_s']} s (rel {r['given_rel']:.1e})"
                      if "given_period_s" in r else ""))
        lines.append("  timing: " + "; ".join(
            f"{v}: " + (", ".join(f"opens {a:.4f} s, open {d:.4f} s" for a, d in zip(t['opens_at_s'], t['open_for_s']))
                        or t["state"]) for v, t in r["timing"].items()))
    lines += ["", "## Sequencer: multipliers against the finite-difference step", "",
              "Central differences at the relative step h and at 2h; error = largest change of a multiplier "
              "between the two.", "",
              "| rel. step h | leading | second | trivial - 1 | error estimate |", "|---:|---:|---:|---:|---:|"]
    for s in sweep:
        lines.append(f"| {s['rel_step']:.0e} | {s['leading']:.10f} | {s['second']:.6g} | "
                     f"{s['trivial_minus_1']:.1e} | {s['error']:.1e} |")
    (HERE / "shooting.md").write_text("\n".join(lines) + "\n")
    for r in rows:
        r.pop("orbit", None)
    (HERE / "shooting.json").write_text(json.dumps({"rows": rows, "fd_sweep": sweep}, indent=1, default=str) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

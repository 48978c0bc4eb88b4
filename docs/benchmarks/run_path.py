"""Wall time of the same scipy runs in two checkouts (old run path vs new run path).

What it measures: for each case (two single-valve runs, two scenes; scipy back end,
default settings) the wall time of the run call alone -- not imports, not the first
(warm-up) run, which pays one-off costs such as symbolic assembly caches.

How: every measurement is a fresh subprocess ``sys.executable -c CODE`` with
``PYTHONPATH=<checkout>``; it imports, runs once to warm up, then times ``--repeats``
runs in-process with ``time.perf_counter`` and prints JSON (times, scipy stats of one
run). A run whose warm-up takes longer than LONG_RUN_S is timed once only (noted in
the report).

Why interleaved medians: the machine is a shared 2-core box whose speed drifts
(other jobs, thermal/frequency changes). Running all old then all new would fold the
drift into the comparison. So each round runs old and new back to back (order
alternated every round), the per-round ratio new/old compares two measurements taken
under nearly the same conditions, and medians (not means) discard the occasional
disturbed round. The ratio range (min..max over rounds) shows how much noise remains.

    git worktree add /tmp/old_main 54b76d6     # the commit before the one run path
    python3 docs/benchmarks/run_path.py --old /tmp/old_main --new .
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import shlex
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
LONG_RUN_S = 20.0  # a warm-up longer than this -> only one timed repeat

# The single-valve snippets: (old imports, new imports); the body is shared.
VALVE = ("from analog.params import ValveSystem, preset, InitialState\n"
         "from analog.simulate import simulate as run_valve\n",
         "from analog.model.params import ValveSystem, preset, InitialState\n"
         "from analog.backends.simulate import simulate_valve as run_valve\n")
SCENE = ("from analog.circuit.scene import load_scene\nfrom analog.circuit.run import run_scene\n",
         "from analog.scenes.scene import load_scene\nfrom analog.scenes.run import run_scene\n")


def valve_body(model: str, q_slpm: float) -> str:
    return (f"s = ValveSystem(preset({model!r}, damping=20.0), {q_slpm!r})\n"
            "st = InitialState.closed(s.valve)\n"
            "def run():\n"
            "    r = run_valve(s, st, 30.0, 'scipy'); r.raise_for_status(); return r\n")


def scene_body(name: str) -> str:
    return (f"sc = load_scene({name!r})\n"
            "def run():\n"
            "    r = run_scene(sc, ('scipy',))['scipy']; r.raise_for_status(); return r\n")


CASES = [
    ("single valve, initial model, Q_in 4 SLPM, b 20, 30 s, closed start", VALVE, valve_body("initial", 4.0)),
    ("single valve, modified model, Q_in 15 SLPM, b 20, 30 s, closed start", VALVE, valve_body("modified", 15.0)),
    ("scene pinch-damping (scipy)", SCENE, scene_body("pinch-damping")),
    ("scene sequencer (scipy)", SCENE, scene_body("sequencer")),
]

# Timing harness run in the child after the case's imports and body (defines run()).
TIMER = """
import json, time
t0 = time.perf_counter(); r = run(); warm = time.perf_counter() - t0
n = 1 if warm > {long!r} else {repeats!r}
times = []
for _ in range(n):
    t0 = time.perf_counter(); r = run(); times.append(time.perf_counter() - t0)
stats = {{k: (v if isinstance(v, (int, float, str, bool)) or v is None else repr(v)) for k, v in r.stats.items()}}
print(json.dumps({{"warmup_s": warm, "times_s": times, "stats": stats}}))
"""


def measure(checkout: str, code: str) -> dict:
    """One fresh subprocess in ``checkout``; returns its JSON (last stdout line)."""
    env = dict(os.environ, PYTHONPATH=checkout)
    p = subprocess.run([sys.executable, "-c", code], env=env, cwd=checkout,
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"child failed in {checkout} (rc {p.returncode}):\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def commit(checkout: str) -> str:
    """HEAD of a checkout (read-only ``git rev-parse``), or '?'."""
    p = subprocess.run(["git", "-C", checkout, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return p.stdout.strip() or "?"


def run_case(label, imports, body, sides, rounds, repeats, log) -> dict:
    """R interleaved rounds of (old, new), order alternated each round."""
    codes = {side: imports[i] + body + TIMER.format(long=LONG_RUN_S, repeats=repeats)
             for i, side in enumerate(("old", "new"))}
    per_round = []
    for k in range(rounds):
        order = ("old", "new") if k % 2 == 0 else ("new", "old")
        res = {side: measure(sides[side], codes[side]) for side in order}
        ratio = statistics.median(res["new"]["times_s"]) / statistics.median(res["old"]["times_s"])
        per_round.append({"order": order, "old": res["old"], "new": res["new"], "ratio_new_old": ratio})
        log(f"  round {k + 1}/{rounds} ({'/'.join(order)}): old {res['old']['times_s']} "
            f"new {res['new']['times_s']} ratio {ratio:.3f}")
    ratios = [r["ratio_new_old"] for r in per_round]
    out = {"case": label, "rounds": per_round, "ratio_median": statistics.median(ratios),
           "ratio_min": min(ratios), "ratio_max": max(ratios)}
    for side in ("old", "new"):
        times = [t for r in per_round for t in r[side]["times_s"]]
        out[side] = {"median_s": statistics.median(times), "n_times": len(times),
                     "repeats_used": sorted({len(r[side]["times_s"]) for r in per_round}),
                     "stats": per_round[0][side]["stats"]}
    return out


def markdown(meta: dict, cases: list[dict]) -> str:
    lines = ["# Run-path benchmark: old vs new checkout (scipy back end)", "",
             f"- Command: `{meta['command']}` (cwd `{meta['cwd']}`)",
             f"- Date: {meta['date']}",
             f"- `nproc`: {meta['nproc']}; Python {meta['python']}",
             f"- Old: `{meta['old']}` @ {meta['old_commit']}; new: `{meta['new']}` @ {meta['new_commit']}",
             f"- {meta['rounds']} interleaved rounds (old/new order alternated), each side a fresh subprocess: "
             f"import, 1 warm-up run, {meta['repeats']} timed repeats (perf_counter). Medians over all timed "
             "repeats per side; ratio = median(new)/median(old) within a round, median and range over rounds.",
             "- Ratio < 1 means the new checkout is faster.", ""]
    for c in cases:
        o, n = c["old"], c["new"]
        lines += [f"## {c['case']}", "",
                  "| old median s | new median s | median ratio new/old | ratio range |",
                  "|---:|---:|---:|---:|",
                  f"| {o['median_s']:.3f} | {n['median_s']:.3f} | {c['ratio_median']:.3f} | "
                  f"{c['ratio_min']:.3f} .. {c['ratio_max']:.3f} |", "",
                  f"Work done (scipy stats of one run): old nfev {o['stats'].get('nfev')}, steps "
                  f"{o['stats'].get('steps')}; new nfev {n['stats'].get('nfev')}, steps {n['stats'].get('steps')}."]
        if o["repeats_used"] != [meta["repeats"]] or n["repeats_used"] != [meta["repeats"]]:
            lines.append(f"Repeats reduced (a run took more than {LONG_RUN_S:.0f} s): old {o['repeats_used']}, "
                         f"new {n['repeats_used']} per round.")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default="/tmp/old_main", help="old checkout (PYTHONPATH)")
    ap.add_argument("--new", default=str(HERE.parents[1]), help="new checkout (PYTHONPATH)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out-json", default=str(HERE / "run_path.json"))
    ap.add_argument("--out-md", default=str(HERE / "run_path.md"))
    a = ap.parse_args(argv)
    sides = {"old": str(Path(a.old).resolve()), "new": str(Path(a.new).resolve())}
    meta = {"command": shlex.join([Path(sys.executable).name, *sys.argv]), "cwd": os.getcwd(),
            "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
            "nproc": subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip(),
            "python": sys.version.split()[0], "old": sides["old"], "new": sides["new"],
            "old_commit": commit(sides["old"]), "new_commit": commit(sides["new"]),
            "rounds": a.rounds, "repeats": a.repeats}
    log = lambda s: print(s, flush=True)  # noqa: E731
    cases = []
    for label, imports, body in CASES:
        log(label)
        cases.append(run_case(label, imports, body, sides, a.rounds, a.repeats, log))
    Path(a.out_json).write_text(json.dumps({"meta": meta, "cases": cases}, indent=1) + "\n")
    Path(a.out_md).write_text(markdown(meta, cases))
    log(f"wrote {a.out_json} and {a.out_md}")


if __name__ == "__main__":
    main()

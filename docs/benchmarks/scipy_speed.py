"""The hand-driven scipy loop against the solve_ivp loop it replaced, on the 30 s oscillator
(initial model, Q_in 4 SLPM, b 20 N s/mm, closed start), warm, in one process.

The old loop is ``analog/backends/ode/integrate.py`` as of commit ``OLD_COMMIT`` (one
``solve_ivp`` call per segment), read with ``git show`` into a temporary module, so this script
needs the git history. Each run is ``simulate_valve`` (set-up, run and traces: what a user
waits for) with the scipy back end's ``integrate`` set to the old or the new loop for that run.
Rounds are interleaved (order rotated each round); ratios are medians of per-round ratios.
Errors: worst of period and peaks against a DOP853 reference (rtol 1e-13) over the second
half, as in the work-precision study; ``identical`` says whether both loops gave the same
points and traces bit for bit.

    PYTHONPATH=. python3 docs/benchmarks/scipy_speed.py --rounds 7   # from the repository root
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
#: The last commit with the solve_ivp loop.
OLD_COMMIT = "7b77848"


def old_loop(commit: str):
    """``integrate`` of ``analog/backends/ode/integrate.py`` at ``commit``, as a fresh module."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:analog/backends/ode/integrate.py"],
                         check=True, capture_output=True, text=True).stdout
    tmp = Path(tempfile.mkdtemp()) / f"integrate_{commit}.py"
    tmp.write_text(src)
    spec = importlib.util.spec_from_file_location(tmp.stem, tmp)
    module = importlib.util.module_from_spec(spec)
    sys.modules[tmp.stem] = module   # dataclasses look their module up there
    spec.loader.exec_module(module)
    old = module.integrate

    def integrate(ode, duration_s, settings, dense_output=False, progress=None):
        # the old loop had no progress reports; today's back end passes the argument
        return old(ode, duration_s, settings, dense_output)
    return integrate


@contextlib.contextmanager
def scipy_loop(loop):
    """The scipy back end with ``loop`` as its integrator for the duration of the block."""
    from analog.backends.ode import backend
    saved = backend.integrate
    backend.integrate = loop
    try:
        yield
    finally:
        backend.integrate = saved


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--old-commit", default=OLD_COMMIT)
    ap.add_argument("--out-json", default=str(HERE / "scipy_speed.json"))
    ap.add_argument("--out-md", default=str(HERE / "scipy_speed.md"))
    args = ap.parse_args(argv)
    from analog.backends.ode.integrate import integrate as new
    from analog.backends.presets import solver_preset
    from analog.backends.settings import ScipySettings
    from analog.backends.simulate import simulate_valve
    from compare import cases as cs
    from compare.errors import errors, headline
    from compare.reference import reference

    old = old_loop(args.old_commit)
    case = cs.oscillator(30.0)
    ref = reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)
    settings = {"default": ScipySettings(), "balanced": solver_preset("balanced").settings["scipy"]}
    loops = {"old": old, "new": new}

    def run(setting, loop):
        with scipy_loop(loops[loop]):
            return simulate_valve(case.system, case.start, case.duration_s, "scipy",
                                  settings={"scipy": settings[setting]}).raise_for_status()

    runs = {f"{s} {lp}": (s, lp) for s in settings for lp in loops}
    err, stats, first = {}, {}, {}
    for name, (s, lp) in runs.items():   # warm-up, and the error of each
        r = run(s, lp)
        first[name] = r
        err[name] = headline(errors(r, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s),
                             ref.features.mode)
        stats[name] = {k: r.stats[k] for k in ("steps", "nfev", "njev", "events", "segments")}
    identical = {s: bool(np.array_equal(first[f"{s} old"].t_s, first[f"{s} new"].t_s) and all(
        np.array_equal(first[f"{s} old"].traces[k], first[f"{s} new"].traces[k]) for k in first[f"{s} old"].traces))
        for s in settings}
    names = list(runs)
    times = {n: [] for n in names}
    for k in range(args.rounds):
        order = names[k % len(names):] + names[:k % len(names)]
        for n in order:
            t0 = time.perf_counter()
            run(*runs[n])
            times[n].append(time.perf_counter() - t0)
    med = {n: statistics.median(v) for n, v in times.items()}
    ratios = {f"{s}: old / new": statistics.median([a / b for a, b in zip(times[f"{s} old"], times[f"{s} new"])])
              for s in settings}
    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rounds": args.rounds, "old_commit": args.old_commit,
              "command": "PYTHONPATH=. python3 docs/benchmarks/scipy_speed.py " + " ".join(argv or sys.argv[1:]),
              "settings": {s: repr(v) for s, v in settings.items()}, "median_wall_s": med, "error": err,
              "identical": identical, "stats": stats, "ratios": ratios, "times_s": times}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# scipy back end: the hand-driven loop against solve_ivp, 30 s oscillator", "",
             f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} interleaved rounds after "
             "a warm-up, one process",
             f"- old: `analog/backends/ode/integrate.py` at {args.old_commit} (solve_ivp per segment); "
             "new: the OdeSolver driven by hand",
             f"- default: `{settings['default']!r}`; balanced: `{settings['balanced']!r}`", "",
             "| run | median wall [ms] | error (period, peaks) | steps | nfev |", "|---|---:|---:|---:|---:|"]
    for n in names:
        lines.append(f"| {n} | {med[n] * 1e3:.1f} | {err[n]:.2e} | {stats[n]['steps']} | {stats[n]['nfev']} |")
    lines += ["", "| ratio (median of per-round ratios) | value | same points and traces, bit for bit |",
              "|---|---:|---|"]
    lines += [f"| {k} | {v:.2f}x | {'yes' if identical[k.split(':')[0]] else 'no'} |" for k, v in ratios.items()]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

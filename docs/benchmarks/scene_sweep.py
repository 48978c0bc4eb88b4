"""Throughput of a 441-point scene sweep on the compiled back end, in process: the sequencer scene
(two valves, two bellows) over the damping of each valve, 21 x 21 values of 10..40 N s/mm, its
30 s runs as compiled batches (``SceneCase.evaluate_batch``, a chunk a call on all cores).

``run_sweep`` on a warm process (the scene's compiled code loaded by a one-point sweep first),
the table written as the CLI writes it, with the scene's own solver settings and with the
``balanced`` and ``fast`` presets; the settings interleaved in every round, medians over the
rounds. The CLI form of each: ``analog sweep --scene sequencer --grid v1__damping=10:40:21
--grid v2__damping=10:40:21 --backend compiled [--preset P] --out DIR``.

    python3 docs/benchmarks/scene_sweep.py --rounds 5
"""

from __future__ import annotations

import argparse
import collections
import datetime
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
GRID = {"v1__damping": list(np.linspace(10.0, 40.0, 21)), "v2__damping": list(np.linspace(10.0, 40.0, 21))}
SETTINGS = ("scene", "balanced", "fast")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out-json", default=str(HERE / "scene_sweep.json"))
    ap.add_argument("--out-md", default=str(HERE / "scene_sweep.md"))
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from analog.backends.presets import solver_preset
    from analog.studies.sweep import run_sweep
    from analog.studies.sweep.cases import SceneCase

    cases = {
        name: SceneCase(
            scene="sequencer",
            backend="compiled",
            settings=None if name == "scene" else {"compiled": solver_preset(name).settings["compiled"]},
        )
        for name in SETTINGS
    }
    for case in cases.values():  # loads the compiled code
        run_sweep(case, {"v1__damping": [20.0]}, progress=False)
    rate: dict[str, list[float]] = {n: [] for n in SETTINGS}
    modes: dict[str, dict] = {}
    load = [os.getloadavg()]
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for name in SETTINGS[r % len(SETTINGS) :] + SETTINGS[: r % len(SETTINGS)]:
                out = Path(tmp) / f"{name}-{r}"
                t0 = time.perf_counter()
                res = run_sweep(cases[name], GRID, out=out, progress=False)
                dt = time.perf_counter() - t0
                rows = res.rows if hasattr(res, "rows") else res
                if len(rows) != 441 or any(row.get("status") != "ok" for row in rows):
                    raise SystemExit(f"{name}: not every point ran ({len(rows)} rows)")
                rate[name].append(441 / dt)
                modes[name] = dict(collections.Counter(str(row.get("mode")) for row in rows))
                print(r, name, round(441 / dt, 1), "points/s", flush=True)
    load.append(os.getloadavg())
    med = {n: statistics.median(v) for n, v in rate.items()}
    report = {
        "command": "python3 docs/benchmarks/scene_sweep.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "nproc": os.cpu_count(),
        "rounds": args.rounds,
        "load_avg": load,
        "median_points_per_s": med,
        "points_per_s": rate,
        "modes": modes,
        "settings": {n: None if c.settings is None else repr(c.settings["compiled"]) for n, c in cases.items()},
    }
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# A 441-point scene sweep on the compiled back end, in process",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} rounds, the settings interleaved; "
        f"load average (1/5/15 min) before: {' '.join(f'{x:.2f}' for x in load[0])}, "
        f"after: {' '.join(f'{x:.2f}' for x in load[1])}",
        "- The sequencer scene over `v1__damping` x `v2__damping` = 21 x 21 values of 10..40 N s/mm, 30 s "
        "runs, `run_sweep` in a warm process (the CLI's `analog sweep --scene sequencer --grid "
        "v1__damping=10:40:21 --grid v2__damping=10:40:21 --backend compiled [--preset P] --out DIR`)",
        "",
        "| settings | compiled settings | median points/s | modes (last round) |",
        "|---|---|---:|---|",
    ]
    for n in SETTINGS:
        lines.append(f"| {n} | {report['settings'][n] or 'the scene own'} | {med[n]:.0f} | {modes[n]} |")
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

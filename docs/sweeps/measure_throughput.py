"""Throughput of ``run_sweep`` on this machine: 30 s oscillator runs (initial model, Q_in = 4
SLPM, b = 20, closed start) per second, for 1 and 2 local worker processes, and in-process
serially as the baseline measured in the same run. Medians of repeats; pool start-up excluded
(each pool is warmed with one task per worker first).

    python docs/sweeps/measure_throughput.py [--points 40] [--repeats 3] [--out docs/sweeps/throughput.json]

Settings measured: the ``balanced`` solver preset when ``analog.backends.presets`` exists, and an
explicit loose setting (reltol 1e-3, TSTEP 10 ms, TMAX = ngspice's own cap) in any case.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from dataclasses import asdict

from analog.backends.settings import SpiceSettings
from analog.studies.sweep import SingleValveCase, local_executor, run_sweep

LOOSE = SpiceSettings(reltol=1e-3, tstep_s=1e-2, tmax_s=None)


def _settings() -> dict[str, SpiceSettings]:
    out = {}
    try:
        from analog.backends.presets import solver_preset
        out["balanced"] = solver_preset("balanced").settings["spice"]
    except ImportError:
        pass
    out["loose"] = LOOSE
    return out


def _serial(case: SingleValveCase, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        row = case.evaluate()
        assert row["status"] == "ok" and row["mode"] == "oscillation", row
    return n / (time.perf_counter() - t0)


def _pool(case: SingleValveCase, n: int, workers: int, repeats: int) -> list[float]:
    rates = []
    with local_executor(workers) as ex:
        run_sweep(case, {"damping": [20.0] * workers}, executor=ex, progress=False)  # warm-up
        for _ in range(repeats):
            res = run_sweep(case, {"damping": [20.0] * n}, executor=ex, progress=False)
            assert res.status_counts() == {"ok": n}, res.status_counts()
            rates.append(res.runs_per_s)
    return rates


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    report = {"cpus": len(os.sched_getaffinity(0)), "load_avg_start": os.getloadavg(), "cases": {}}
    for label, settings in _settings().items():
        case = SingleValveCase(model="initial", q_in_slpm=4.0, overrides=(("damping", 20.0),),
                               duration_s=30.0, settings={"spice": settings})
        case.evaluate()  # load ngspice and render the netlist once
        serial = [_serial(case, max(5, args.points // 4)) for _ in range(args.repeats)]
        one = _pool(case, args.points, 1, args.repeats)
        two = _pool(case, args.points, 2, args.repeats)
        entry = {"settings": asdict(settings), "serial_runs_per_s": serial, "workers_1_runs_per_s": one,
                 "workers_2_runs_per_s": two, "median_serial": statistics.median(serial),
                 "median_1": statistics.median(one), "median_2": statistics.median(two)}
        entry["speedup_2_over_1"] = entry["median_2"] / entry["median_1"]
        report["cases"][label] = entry
        print(f"{label:9s} serial {entry['median_serial']:6.2f}/s  1 worker {entry['median_1']:6.2f}/s  "
              f"2 workers {entry['median_2']:6.2f}/s  (x{entry['speedup_2_over_1']:.2f})  {settings}", flush=True)
    report["load_avg_end"] = os.getloadavg()
    print(f"load average at start {report['load_avg_start']}, at end {report['load_avg_end']}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(report, fh, indent=2)
            fh.write("\n")


if __name__ == "__main__":
    main()

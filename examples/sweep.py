"""Sweep the single valve over its inflow: one row per point, in parallel processes.

``SingleValveCase`` is one run of the paper's circuit (preset, overrides, Q_in, C0, start,
duration, back end); ``run_sweep`` runs it at every point of the grid and returns the table
(``out=FOLDER`` would make it a resumable CSV; here it stays in memory). ``SceneCase`` does the
same for a scene, with axes ``<valve>__<field>``. Prints one line per point.
Run: python3 examples/sweep.py
"""

from analog.studies.sweep import SingleValveCase, run_sweep

if __name__ == "__main__":   # the workers are processes: they import this file
    case = SingleValveCase(model="initial", duration_s=8.0, backend="scipy")
    result = run_sweep(case, {"q_in_slpm": [3.0, 5.0, 8.0]}, workers=2)
    for row in result.rows:
        print(f"Q_in = {row['q_in_slpm']:4.1f} SLPM: {row['status']}, {row['mode']}, period {row['period_s']:.3f} s, "
              f"Delta p max {row['dp_max_kpa']:.1f} kPa")
    print(f"{result.n_run} points, {result.status_counts()}")

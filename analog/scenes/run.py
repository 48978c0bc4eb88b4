"""Run a scene in one or both back ends, judge its checks, write its files.

``check_rows`` turns each check window of a scene into one row of named metrics per back end
(mode, period, peaks, final pressure and position, first opening time), the same rows that
``compare/equivalence.py`` tabulates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, cast

from analog.results.metrics import compute_metrics, crossings
from analog.results.files import netlist_file, to_json, trace_timeseries_csv, write_run_files
from analog.backends.result import Run
from analog.circuit.elements.valve import Valve
from analog.scenes.scene import Check, Scene
from analog.backends import registry
from analog.backends.simulate import simulate


def run_scene(
    scene: Scene,
    backends: Sequence[str] = ("spice", "scipy"),
    *,
    lean: bool = True,
    duration_s: float | None = None,
    settings: Mapping[str, Any] | None = None,
    timeout_s: float | None = None,
    progress=None,
) -> dict[str, Run]:
    """Back end -> result of the scene, through the one run path (``backends.simulate``: retry
    ladder, optional isolation). ``duration_s`` shortens it (e.g. for a quick test);
    ``settings`` (back end -> its settings, e.g. a preset's) replace the scene's own for the back
    ends they name; ``timeout_s`` runs each back end in an isolated worker with that time limit
    (s); ``progress`` is passed to each run (``backends.simulate``)."""
    duration = scene.duration_s if duration_s is None else duration_s
    chosen = {**scene.solver, **registry.check_settings(settings)}  # each back end's own table, never another's
    return {
        b: simulate(
            scene.circuit,
            duration,
            b,
            chosen,
            scene.saves,
            lean=lean,
            timeout_s=timeout_s,
            progress=progress,
            measures=scene_measures(scene) if registry.backend(b).netlist else (),
        )
        for b in backends
    }


def scene_measures(scene: Scene) -> tuple[str, ...]:
    """The ``.meas``/``.print`` lines of the scene's ngspice netlist, so that ``ngspice -b`` on the
    netlist ``--out`` writes runs and prints them: a hand-written netlist's own, else its check
    windows' (``default_checks`` without checks), else each node's pressure range."""
    from analog.scenes.measures import measure_lines, node_measure_lines

    if scene.measures:
        return scene.measures
    return tuple(measure_lines(scene, scene.checks or default_checks(scene)) or node_measure_lines(scene))


UNKNOWN = "-"


def default_checks(scene: Scene) -> tuple[Check, ...]:
    """Without checks (a hand-written netlist, a scene without [[checks]]): every valve whose
    traces the scene saves (its x, q and the pressures at its ports, which the metrics need)
    over the second half, no expectation."""
    half = 0.5 * scene.duration_s

    def measurable(v) -> bool:
        needed = [f"x({v.name})", f"q({v.name})"] + [f"p({n})" for n in (v.inlet, v.outlet) if n != "atm"]
        return all(name in scene.saves for name in needed)

    return tuple(Check(v.name, half, scene.duration_s, UNKNOWN) for v in scene.circuit.valves if measurable(v))


def first_opening_s(result: Run, valve) -> float:
    """Time of the first upward x_open crossing of a valve, s (NaN if it never opens)."""
    ups = crossings(result.t_s, result.traces[f"x({valve.name})"], valve.valve.x_open_mm, +1)
    return float(ups[0]) if len(ups) else float("nan")


def check_rows(scene: Scene, results: dict[str, Run]) -> list[dict]:
    """One row per (check window, back end): the expected mode, what came out, the metrics."""
    rows = []
    checks = scene.checks or default_checks(scene)
    for check in checks:
        valve = cast(Valve, scene.circuit.element(check.valve))  # a check names a valve (the scene refuses another)
        for backend, res in results.items():
            row = {
                "scene": scene.name,
                "backend": backend,
                "valve": check.valve,
                "t_from_s": check.t_from_s,
                "t_to_s": check.t_to_s,
                "expected": check.mode,
                "status": res.status,
                "wall_s": res.wall_s,
            }
            if res.ok and len(res.t_s) and res.t_s[-1] >= check.t_to_s * (1 - 1e-9):
                m = compute_metrics(res.valve(valve.name), valve.valve, check.t_from_s, check.t_to_s)
                row.update(
                    {
                        "mode": m.mode,
                        "period_s": m.period_s,
                        "dp_max_kpa": m.dp_max_kpa,
                        "dp_min_kpa": m.dp_min_kpa,
                        "dp_final_kpa": m.dp_final_kpa,
                        "x_final_mm": m.x_final_mm,
                        "t_first_open_s": first_opening_s(res, valve),
                    }
                )
            else:
                row["mode"] = "failed" if not res.ok else "not reached"
            row["ok"] = row["mode"] == check.mode if check.mode != UNKNOWN else None
            rows.append(row)
    return rows


def write_scene_run(out_dir: Path, scene: Scene, results: dict[str, Run], rows: list[dict]) -> list[Path]:
    """The scene's run folder: timeseries.csv and plot.png (when a back end produced traces),
    summary.json (always) and (when ngspice ran) netlist.cir; returns the paths written."""
    from analog.scenes.plot import plot_scene

    summary = {
        "scene": scene.name,
        "title": scene.title,
        "paper": scene.paper,
        "duration_s": scene.duration_s,
        "runs": [
            {"backend": b, "status": r.status, "message": r.message, "wall_s": r.wall_s, "stats": r.stats}
            for b, r in results.items()
        ],
        "checks": rows,
    }
    units = [scene.circuit.trace_unit(n) for n in scene.saves]
    runs = list(results.values())
    any_data = any(r.ok for r in runs)  # a folder of failed runs holds no empty table or figure
    files: dict[str, str | bytes] = (
        {"timeseries.csv": trace_timeseries_csv(runs, scene.saves, units)} if any_data else {}
    )
    files["summary.json"] = to_json(summary) + "\n"
    if any_data:
        files["plot.png"] = plot_scene(scene, results, rows)
    return write_run_files(out_dir, {**files, **netlist_file(runs)})

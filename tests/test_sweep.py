"""Sweeps: grids, any Executor (local processes, threads, a Dask LocalCluster on loopback),
per-point status, and a table that resumes after the sweep is killed."""

from __future__ import annotations

import ctypes
import math
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from analog.cli.main import main
from analog.backends.isolation import CRASHED, TIMEOUT, close_workers
from analog.model.params import ParameterError
from analog.backends.result import OK
from analog.backends.settings import SpiceSettings
from analog.studies.sweep import (
    INVALID,
    META_NAME,
    TABLE_NAME,
    SingleValveCase,
    check_grid,
    grid_points,
    local_executor,
    parse_axis,
    read_table,
    run_sweep,
)

#: Loose, fast settings (the sweep machinery is under test, not accuracy).
FAST = SpiceSettings(reltol=1e-3, tstep_s=1e-2, tmax_s=1e-2)
FAST_FLAGS = ["--reltol", "1e-3", "--tstep", "1e-2", "--tmax", "1e-2"]
#: Columns that depend on the machine (time, process), not on the physics.
MACHINE_COLUMNS = ("wall_s", "pid")
GRID = {"damping": (10.0, 40.0), "q_in_slpm": (2.0, 4.0, 8.0)}


def _physics(row: dict) -> dict:
    """The row without machine columns, NaN as None (NaN != NaN would fail any comparison)."""
    return {
        k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items() if k not in MACHINE_COLUMNS
    }


@pytest.fixture(scope="module")
def case():
    return SingleValveCase(model="initial", duration_s=4.0, settings={"spice": FAST})


@pytest.fixture(scope="module")
def direct_rows(case):
    """Every point of GRID evaluated here, in this process, one after another."""
    rows = []
    for i, values in enumerate(grid_points(GRID)):
        row = {**values, **case.with_values(values).evaluate(), "index": i}
        rows.append(row)
    return rows


def test_axis_specs():
    assert parse_axis("damping=1,2.5,4") == ("damping", (1.0, 2.5, 4.0))
    name, lin = parse_axis("qin=1:40:21")
    assert name == "qin" and len(lin) == 21 and lin[0] == 1.0 and math.isclose(lin[-1], 40.0)
    _, log = parse_axis("damping=2:2000:4:log")
    ratios = [b / a for a, b in zip(log, log[1:])]
    assert all(math.isclose(r, 10.0) for r in ratios)  # 2, 20, 200, 2000
    for bad, field in (
        ("damping", "grid"),
        ("damping=", "grid"),
        ("damping=1:2", "grid damping"),
        ("damping=0:10:5:log", "log axis"),
        ("damping=1:2:0", "N must"),
        ("damping=1,nan", "finite"),
        ("damping=1:2:3:cubic", "lin|log"),
    ):
        with pytest.raises(ParameterError, match=field):
            parse_axis(bad)


def test_grid_checks_names_and_aliases(case):
    assert check_grid(case, {"qin": [1, 2], "b": [3]}) == {"q_in_slpm": (1.0, 2.0), "damping": (3.0,)}
    for bad, msg in (
        ({"Damping": [1]}, "lower-case"),
        ({"dampin": [1]}, "unknown axis"),
        ({"damping": []}, "no values"),
        ({"damping": "12"}, "list of numbers"),
        ({}, "at least one"),
    ):
        with pytest.raises(ParameterError, match=msg):
            check_grid(case, bad)


@pytest.mark.spice
def test_local_processes_give_the_rows_of_direct_runs(case, direct_rows):
    with local_executor(2) as ex:
        res = run_sweep(case, GRID, executor=ex, progress=False)
    assert [_physics(r) for r in res.rows] == [_physics(r) for r in direct_rows]
    assert res.n_run == 6 and res.n_pending == 0 and all(r["pid"] != os.getpid() for r in res.rows)


@pytest.mark.spice
def test_dask_local_cluster_on_loopback_gives_the_same_rows(case, direct_rows, tmp_path, capsys):
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        rc = main(
            [
                "sweep",
                "--duration",
                "4",
                *FAST_FLAGS,
                "--grid",
                "damping=10,40",
                "--grid",
                "qin=2,4,8",
                "--scheduler",
                cluster.scheduler_address,
                "--out",
                str(tmp_path),
                "--no-progress",
            ]
        )
        worker_pids = {w.pid for w in cluster.workers.values()}
    assert rc == 0, capsys.readouterr().err
    _, rows = read_table(tmp_path / TABLE_NAME)  # in the order the points finished
    rows.sort(key=lambda r: r["index"])
    assert [_physics(r) for r in rows] == [_physics(r) for r in direct_rows]
    assert {r["pid"] for r in rows} <= worker_pids


@pytest.mark.spice
def test_per_point_status_invalid_and_timeout_do_not_stop_the_sweep():
    # No stable open equilibrium at Q_in = 0: that point is 'invalid', the other regulates.
    eq = SingleValveCase(model="modified", start="equilibrium", duration_s=2.0, settings={"spice": FAST})
    with ThreadPoolExecutor(2) as ex:
        res = run_sweep(eq, {"q_in_slpm": [0.0, 15.0]}, executor=ex, progress=False)
    assert [r["status"] for r in res.rows] == [INVALID, OK]
    assert "no stable open equilibrium" in res.rows[0]["message"] and res.rows[1]["mode"] == "regulation"
    # A transient that would take hours is stopped at its time limit; the short one finishes.
    # 1e-6 s steps: 1e3 steps for the short point (milliseconds), 3e7 for the long one (hours).
    hang = SingleValveCase(duration_s=2.0, settings={"spice": SpiceSettings(tstep_s=1e-6, tmax_s=1e-6)})
    try:
        with ThreadPoolExecutor(2) as ex:
            res = run_sweep(
                hang, {"duration_s": [1e-3, 30.0]}, executor=ex, isolate=True, timeout_s=3.0, progress=False
            )
    finally:
        close_workers()
    assert [r["status"] for r in res.rows] == [OK, TIMEOUT] and "time limit of 3 s" in res.rows[1]["message"]


@dataclass(frozen=True)
class CrashingCase(SingleValveCase):
    """A case whose run segfaults at Q_in = 13 (stands for a crash inside libngspice)."""

    def evaluate(self) -> dict:
        if self.q_in_slpm == 13.0:
            ctypes.string_at(0)
        return super().evaluate()


@pytest.mark.spice
def test_a_crashing_point_is_recorded_and_the_rest_run(monkeypatch):
    # The isolated workers must import this module to unpickle CrashingCase.
    monkeypatch.setenv("PYTHONPATH", str(Path(__file__).parent))
    close_workers()
    try:
        with ThreadPoolExecutor(2) as ex:
            res = run_sweep(
                CrashingCase(duration_s=2.0, settings={"spice": FAST}),
                {"q_in_slpm": [4.0, 13.0, 8.0]},
                executor=ex,
                isolate=True,
                timeout_s=60.0,
                progress=False,
            )
    finally:
        close_workers()
    assert [r["status"] for r in res.rows] == [OK, CRASHED, OK]
    assert "SIGSEGV" in res.rows[1]["message"]


def test_a_different_sweep_is_refused_and_the_table_kept(case, tmp_path):
    with ThreadPoolExecutor(1) as ex:
        run_sweep(case, {"damping": [20.0]}, out=tmp_path, executor=ex, progress=False)
        before = (tmp_path / TABLE_NAME).read_text(), (tmp_path / META_NAME).read_text()
        with pytest.raises(ParameterError, match="holds a different sweep"):
            run_sweep(case, {"damping": [30.0]}, out=tmp_path, executor=ex, progress=False)
    assert ((tmp_path / TABLE_NAME).read_text(), (tmp_path / META_NAME).read_text()) == before


@pytest.mark.spice
def test_killed_sweep_resumes_where_it_stopped(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = [
        "sweep",
        "--duration",
        "4",
        *FAST_FLAGS,
        "--grid",
        "damping=10,20,40,80",
        "--grid",
        "qin=2,4,8",
        "--workers",
        "1",
        "--out",
        str(out),
        "--no-progress",
    ]
    # Run the CLI in its own process group and SIGKILL the whole group once some rows are in.
    proc = subprocess.Popen(
        [sys.executable, "-m", "analog.cli.main", *argv],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120.0
    table = out / TABLE_NAME
    while time.monotonic() < deadline and proc.poll() is None:
        if table.exists() and len(table.read_text().splitlines()) >= 4:  # header + 3 rows
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    _, rows_before = read_table(table)
    assert 3 <= len(rows_before) < 12, "the kill came too late to test resuming"
    with open(table, "a") as fh:  # a line cut short by the kill
        fh.write("11,80.0,8.0,ok,,oscill")
    rc = main(argv)
    assert rc == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert f"{12 - len(rows_before)} run now" in printed and f"{len(rows_before)} found done" in printed
    _, rows = read_table(table)
    assert sorted(r["index"] for r in rows) == list(range(12))  # each point exactly once
    assert all(r["status"] == OK for r in rows)
    done = {r["index"]: r for r in rows}
    assert all(done[r["index"]] == r for r in rows_before)  # what was done is kept as it was


@pytest.mark.spice
def test_ctrl_c_stops_with_130_and_points_in_flight_stay_pending(tmp_path):
    """SIGINT to the whole process group (what Ctrl-C in a terminal does): the isolated workers
    must not die of it and be recorded as crashed; their points stay pending for the resume."""
    out = tmp_path / "sweep"
    argv = [
        "sweep",
        "--duration",
        "4",
        *FAST_FLAGS,
        "--grid",
        "damping=10,20,40,80",
        "--grid",
        "qin=2,4,8",
        "--workers",
        "2",
        "--isolate",
        "--out",
        str(out),
        "--no-progress",
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "analog.cli.main", *argv],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    table = out / TABLE_NAME
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if table.exists() and len(table.read_text().splitlines()) >= 3:  # header + 2 rows
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "run the same command again" in err, err
    _, rows = read_table(table)
    assert 2 <= len(rows) < 12 and all(r["status"] == OK for r in rows)


@pytest.mark.spice
def test_a_scene_is_a_case_with_valve_fields_as_axes(tmp_path, capsys):
    from analog.scenes.run import run_scene
    from analog.results.metrics import compute_metrics
    from analog.studies.sweep import SceneCase

    case = SceneCase("original-valve", duration_s=4.0)
    assert "valve__damping" in case.axes() and "duration_s" in case.axes()
    with pytest.raises(ParameterError, match="unknown axis"):
        check_grid(case, {"damping": [20.0]})  # a scene's axes name their valve
    with pytest.raises(ParameterError, match="damping: must be > 0"):
        case.with_values({"valve__damping": -1.0})
    # Early in this scene the inflow ramps up and the valve is closed: its spring sets x.
    rc = main(
        [
            "sweep",
            "--scene",
            "original-valve",
            "--duration",
            "4",
            "--grid",
            "valve__k_s=3e7,1.5e7",
            "--workers",
            "1",
            "--out",
            str(tmp_path),
            "--no-progress",
        ]
    )
    assert rc == 0, capsys.readouterr().err
    _, rows = read_table(tmp_path / TABLE_NAME)
    rows.sort(key=lambda r: r["index"])
    # The second row is the scene's own run with the valve's k_s replaced.
    scene = case.with_values({"valve__k_s": 1.5e7}).build()
    valve = scene.circuit.element("valve")
    assert valve.valve.k_s == 1.5e7
    direct = run_scene(scene, ("spice",), duration_s=4.0)["spice"]
    m = compute_metrics(direct.valve(valve.name), valve.valve)
    assert rows[1]["status"] == OK and rows[1]["mode"] == m.mode and rows[1]["x_final_mm"] == m.x_final_mm
    assert rows[0]["x_final_mm"] != rows[1]["x_final_mm"]  # the axis changed the run


def _compiled_map_case(duration_s: float) -> SingleValveCase:
    """A point of the modified model's map from the closed start on the compiled back end."""
    from analog.backends.settings import CompiledSettings

    settings = {"compiled": CompiledSettings(rtol=1e-6, atol=1e-8)}
    return SingleValveCase(
        model="modified", start="closed", duration_s=duration_s, backend="compiled", settings=settings
    )


@pytest.mark.compiled
def test_a_compiled_sweep_runs_batches_equal_to_single_points(tmp_path):
    # one compiled call for the chunk, metrics in compiled code, against evaluate() point by point
    case = _compiled_map_case(20.0)
    grid = {"damping": [20.0, 500.0], "q_in_slpm": [5.0, 15.0, 30.0]}
    batch = case.evaluate_batch([{"damping": d, "q_in_slpm": q} for d in grid["damping"] for q in grid["q_in_slpm"]])
    assert len({r["wall_s"] for r in batch}) == 1  # one call, its time shared out
    res = run_sweep(case, grid, out=tmp_path / "map", progress=False)
    assert res.status_counts() == {"ok": 6}
    assert [r["mode"] for r in res.rows] == [r["mode"] for r in batch]
    for row in res.rows:
        single = case.with_values({"damping": row["damping"], "q_in_slpm": row["q_in_slpm"]}).evaluate()
        assert row["mode"] == single["mode"]
        assert row["dp_max_kpa"] == pytest.approx(single["dp_max_kpa"], rel=1e-9)
        assert row["x_final_mm"] == pytest.approx(single["x_final_mm"], abs=1e-9)
        if row["mode"] == "oscillation":
            assert row["period_s"] == pytest.approx(single["period_s"], rel=1e-9)
    again = run_sweep(case, grid, out=tmp_path / "map", progress=False)  # resumes: nothing left to run
    assert again.n_run == 0 and len(again.rows) == 6


@pytest.mark.compiled
def test_a_compiled_batch_makes_each_valve_once_and_keeps_its_bounds(monkeypatch, tmp_path):
    # a map's points share few valves (here two dampings for six points): one ValveParams each,
    # not one per point; Eq. 19's bounds have no damping, so both share one search, which is
    # kept on disk: a new process (its memo emptied here) reads it instead of searching again
    from analog.analysis import kept_bounds
    from analog.model import modes

    monkeypatch.setattr(kept_bounds, "cache_dir", lambda: tmp_path)
    monkeypatch.setattr(kept_bounds, "_FOUND", {})
    case = _compiled_map_case(5.0)
    points = [{"damping": d, "q_in_slpm": q} for d in (20.0, 500.0) for q in (5.0, 15.0, 30.0)]
    searched = []
    real = modes.mode_bounds
    monkeypatch.setattr(modes, "mode_bounds", lambda v: searched.append(v) or real(v))
    rows = case.evaluate_batch(points)
    assert len(searched) == 1 and len(list((tmp_path / "bounds").glob("*.json"))) == 1
    made: dict = {}
    systems = [case._point(v, made)[0] for v in points]
    assert len({id(s.valve) for s in systems}) == 2 and len(made) == 2
    assert [s.valve for s in systems] == [case._point(v)[0].valve for v in points]  # the same valves
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    monkeypatch.setattr(kept_bounds, "_FOUND", {})

    def timeless(rs):  # as text: a NaN period equals itself there
        return repr([{k: v for k, v in r.items() if k != "wall_s"} for r in rs])

    # read from disk: no search, the same rows
    assert timeless(case.evaluate_batch(points)) == timeless(rows) and len(searched) == 1
    assert kept_bounds.kept_mode_bounds(systems[0].valve) == real(systems[0].valve)


def test_kept_bounds_that_cannot_be_read_are_searched_again(monkeypatch, tmp_path):
    from analog.analysis import kept_bounds
    from analog.model.modes import mode_bounds
    from analog.model.params import preset

    monkeypatch.setattr(kept_bounds, "cache_dir", lambda: tmp_path)
    valve = preset("modified")
    expected = mode_bounds(valve)
    monkeypatch.setattr(kept_bounds, "_FOUND", {})
    assert kept_bounds.kept_mode_bounds(valve) == expected
    (entry,) = (tmp_path / "bounds").glob("*.json")
    for text in ("{not json", "[]", '{"x_open_mm": 1.0}', entry.read_text().replace("true", "1").replace("false", "0")):
        entry.write_text(text)
        monkeypatch.setattr(kept_bounds, "_FOUND", {})
        assert kept_bounds.kept_mode_bounds(valve) == expected
        assert kept_bounds._read(entry) == expected  # written anew


@pytest.mark.compiled
def test_a_compiled_scene_sweep_runs_in_batches_equal_to_single_points(tmp_path):
    # a scene of the single valve's structure (constant inflow, chamber, valve to atm): its
    # points go to one compiled call and agree with the scene run point by point
    from analog.backends.settings import CompiledSettings
    from analog.studies.sweep import SceneCase

    scene = tmp_path / "osc.toml"
    scene.write_text(
        'name = "osc"\nduration_s = 20.0\n'
        '[[elements]]\nkind = "flow_source"\nname = "qin"\nnode = "chamber"\nq_slpm = 15.0\n'
        '[[elements]]\nkind = "chamber"\nname = "c0"\nnode = "chamber"\nc = 0.06\n'
        '[[elements]]\nkind = "valve"\nname = "valve"\ninlet = "chamber"\noutlet = "atm"\n'
        'model = "modified"\nset = { damping = 20.0 }\n'
    )
    case = SceneCase(str(scene), backend="compiled", settings={"compiled": CompiledSettings(rtol=1e-6, atol=1e-8)})
    points = [{"valve__damping": d} for d in (20.0, 500.0)]
    batch = case.evaluate_batch(points)
    assert len({r["wall_s"] for r in batch}) == 1  # one call, its time shared out
    assert [r["mode"] for r in batch] == ["oscillation", "regulation"]
    for values, row in zip(points, batch):
        single = case.with_values(values).evaluate()
        assert row["mode"] == single["mode"]
        assert row["dp_max_kpa"] == pytest.approx(single["dp_max_kpa"], rel=1e-9)
        assert row["x_final_mm"] == pytest.approx(single["x_final_mm"], abs=1e-9)
    res = run_sweep(case, {"valve__damping": [20.0, 500.0]}, out=tmp_path / "map", progress=False)
    assert [r["mode"] for r in res.rows] == ["oscillation", "regulation"]


@pytest.mark.compiled
def test_scene_points_of_different_structure_are_refused_as_one_batch():
    from analog.circuit import Chamber, Circuit, FlowSource, Profile, Tube
    from analog.backends.settings import CompiledSettings
    from analog.studies.sweep import circuit_batch_rows

    one = Circuit((FlowSource("in", "n", Profile.constant(1.0)), Chamber("c", "n", 0.05), Tube("t", "n", "atm", 3.0)))
    two = Circuit(
        (
            FlowSource("in", "n", Profile.constant(1.0)),
            Chamber("c", "n", 0.05),
            Tube("t", "n", "m", 3.0),
            Chamber("cm", "m", 0.05),
            Tube("u", "m", "atm", 3.0),
        )
    )
    with pytest.raises(ParameterError, match="one circuit structure"):
        circuit_batch_rows([one, two], 1.0, CompiledSettings(), "t")


@pytest.mark.parametrize(
    "point, refusal",
    [
        ({"damping": -1.0}, "damping"),
        ({"q_in_slpm": float("nan")}, "q_in"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"dampng": 20.0}, "unknown axis"),
    ],
)
def test_a_compiled_batch_refuses_each_point_as_with_values_does(point, refusal):
    # the batch validates its points without building a case for each: the same refusals, before
    # anything compiles (the runner then runs the chunk point by point, each an invalid row)
    case = SingleValveCase(model="modified", backend="compiled")
    with pytest.raises(ParameterError, match=refusal) as by_case:
        case.with_values(point)
    with pytest.raises(ParameterError) as by_batch:
        case.evaluate_batch([{"damping": 20.0}, point])
    assert str(by_batch.value) == str(by_case.value)


@pytest.mark.parametrize(
    "point, refusal",
    [
        ({"v1__damping": -1.0}, "damping"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"v3__damping": 20.0}, "unknown axis"),
    ],
)
def test_a_compiled_scene_batch_refuses_each_point_as_with_values_does(point, refusal):
    from analog.studies.sweep import SceneCase

    case = SceneCase("sequencer", backend="compiled")
    with pytest.raises(ParameterError, match=refusal) as by_case:
        case.with_values(point)
    with pytest.raises(ParameterError) as by_batch:
        case.evaluate_batch([{"v1__damping": 20.0}, point])
    assert str(by_batch.value) == str(by_case.value)


@pytest.mark.parametrize("above", [True, False])
def test_a_batch_point_starting_on_x_open_takes_the_branch_the_circuit_takes(above):
    # exactly on x_open the branch is the one the closed field pushes the dome into, as
    # CircuitOde.initial_branches decides it for a single run
    from analog.backends.ode.assemble import assemble
    from analog.circuit.single_valve import single_valve_circuit
    from analog.model.numeric import ValveFunctions
    from analog.model.params import InitialState, ValveSystem, preset
    from analog.model.physics import OPEN
    from analog.studies.sweep.cases import _open_at_start

    valve = preset("modified")
    p_spring = float(ValveFunctions(valve).spring_pressure_kpa(valve.x_open_mm))
    start = InitialState(p_spring + (1.0 if above else -1.0), valve.x_open_mm)
    [branch] = assemble(single_valve_circuit(ValveSystem(valve, 15.0), start)).initial_branches()
    assert _open_at_start(start, valve.x_open_mm, valve) == int(branch == OPEN) == int(above)
    # off x_open the position alone decides
    assert _open_at_start(InitialState(0.0, valve.x_open_mm + 0.1), valve.x_open_mm, valve) == 1
    assert _open_at_start(InitialState(1e3, valve.x_open_mm - 0.1), valve.x_open_mm, valve) == 0


CLOSE_INTERRUPTED = r"""
import signal, sys, time
from analog.studies.sweep.executors import close_pool, local_executor

def hold(s):
    time.sleep(s)

if __name__ == "__main__":
    ex = local_executor(2)
    futures = [ex.submit(hold, 3.0) for _ in range(4)]
    time.sleep(1.5)  # the workers are busy with the first two
    def ctrl_c(*a):
        raise KeyboardInterrupt
    signal.signal(signal.SIGALRM, ctrl_c)
    signal.setitimer(signal.ITIMER_REAL, 0.05)  # a Ctrl-C while shutdown waits for them
    try:
        close_pool(ex)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
"""


def test_a_ctrl_c_while_a_pool_shuts_down_stops_its_workers_and_the_process_exits(tmp_path):
    """A KeyboardInterrupt inside ProcessPoolExecutor.shutdown left workers that the
    interpreter's exit waited for for ever; close_pool stops them and raises it again."""
    script = tmp_path / "close_interrupted.py"
    script.write_text(CLOSE_INTERRUPTED)
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    assert proc.stdout.splitlines() == ["interrupted"], (proc.stdout, proc.stderr)
    assert proc.returncode == 0 and time.monotonic() - t0 < 20, proc.stderr

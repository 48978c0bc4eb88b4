"""Basins of attraction (``analysis.basins``, ``analog analyze basins``): the compiled map
against individual scipy transients, the single valve's separatrix, bad input and Ctrl-C."""

import io
import json
import signal
import subprocess
import sys

import numpy as np
import pytest

from analog.analysis.basins import FAILED, UNSETTLED, Axis, single_valve_basins
from analog.model.params import InitialState, ValveSystem, preset

#: the paper's Fig. 13 (i): modified model, Q_in = 15 SLPM, b = 20 N s/mm
FIG13 = ValveSystem(preset("modified", damping=20.0), 15.0)
#: a small grid over the (dp0, x0) plane of Fig. 13 B, the whole dome travel
DP0 = Axis("dp0", 0.0, 90.0, 14)
X0 = Axis("x0", -9.2, 12.9, 13, "y")


@pytest.fixture(scope="module")
def fig13_map():
    return single_valve_basins(FIG13, DP0, X0, duration_s=20.0)


def _scipy_mode(dp0, x0):
    """The mode a scipy transient from (dp0 kPa, x0 mm) ends in (metrics over its last half)."""
    from analog.backends.simulate import simulate_valve
    from analog.results.metrics import compute_metrics

    run = simulate_valve(FIG13, InitialState(float(dp0), float(x0)), 12.0, "scipy")
    assert run.ok, run.message
    return compute_metrics(run, FIG13.valve).mode


def _boundary_cells(cells):
    """Cells with a neighbour (right or above) on another attractor: the cells beside the separatrix."""
    out = set()
    ny, nx = cells.shape
    for i in range(ny):
        for j in range(nx):
            for di, dj in ((0, 1), (1, 0)):
                if i + di < ny and j + dj < nx and cells[i, j] != cells[i + di, j + dj]:
                    out.update({(i, j), (i + di, j + dj)})
    return sorted(out)


@pytest.mark.compiled
def test_fig13_map_has_regulation_and_oscillation(fig13_map):
    res = fig13_map
    labels = sorted((a.kind, a.label(res.valve_names)) for a in res.attractors)
    assert labels == [("cycle", "oscillation"), ("steady", "regulation")]
    assert all(a.cells > 0 for a in res.attractors)
    assert not np.any(res.cells == FAILED) and not np.any(res.cells == UNSETTLED)
    cyc = next(a for a in res.attractors if a.kind == "cycle")
    stable = res.stable_cycle  # the scipy Poincare analysis of analysis.cycles
    assert cyc.period_s == pytest.approx(stable.period_s, rel=1e-3)
    assert cyc.dp_max_kpa[0] == pytest.approx(stable.dp_max_kpa, rel=1e-3)


@pytest.mark.compiled
def test_map_agrees_with_scipy_transients(fig13_map):
    """30 random cells and every cell beside a basin boundary: the scipy transient from the
    cell's start ends in the mode of the cell's attractor."""
    res = fig13_map
    rng = np.random.default_rng(13)
    ny, nx = res.cells.shape
    picks = {(int(i), int(j)) for i, j in zip(rng.integers(0, ny, 30), rng.integers(0, nx, 30))}
    boundary = _boundary_cells(res.cells)
    assert boundary, "the map should show both basins"
    picks |= set(boundary)
    xs, ys = res.x.values, res.y.values
    wrong = []
    for i, j in sorted(picks):
        expected = res.attractors[res.cells[i, j]].label(res.valve_names)
        got = _scipy_mode(xs[j], ys[i])
        if got != expected:
            wrong.append(((xs[j], ys[i]), expected, got))
    assert not wrong, wrong


@pytest.mark.compiled
def test_separatrix_bounds_the_regulation_basin(fig13_map):
    """Inside the unstable limit cycle (the separatrix) every cell regulates, outside it every
    cell oscillates (cells within 0.3 grid steps of the cycle aside)."""
    from matplotlib.path import Path

    res = fig13_map
    sep = res.separatrix
    assert sep is not None and not sep.stable and sep.sliding
    reg = next(k for k, a in enumerate(res.attractors) if a.kind == "steady")
    gx, gy = np.meshgrid(res.x.values, res.y.values)
    pts = np.c_[gx.ravel(), gy.ravel()]
    curve = np.c_[sep.dp_kpa, sep.x_mm]
    inside = Path(curve).contains_points(pts).reshape(gx.shape)
    step = np.array([res.x.values[1] - res.x.values[0], res.y.values[1] - res.y.values[0]])
    dist = np.min(np.linalg.norm((pts[:, None, :] - curve[None, :, :]) / step, axis=2), axis=1).reshape(gx.shape)
    far = dist > 0.3
    assert np.sum(inside & far) >= 3
    assert np.all((res.cells == reg)[far] == inside[far])


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "analog.cli.main", "analyze", "basins", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--x", "q0=0:90:10", "--y", "x0=-9:9:10"], "--x: the single valve's start variables are dp0"),
        (["--x", "dp0=0:90:1", "--y", "x0=-9:9:10"], "--x: N must be a whole number in 2..1000"),
        (["--x", "dp0=0:90:1001", "--y", "x0=-9:9:10"], "--x: N must be a whole number in 2..1000"),
        (["--x", "dp0=0:90:10", "--y", "x0=5:5:10"], "--y: LO must be below HI"),
        (["--x", "dp0=-200:90:10", "--y", "x0=-9:9:10"], "below vacuum"),
        (["--x", "dp0=0:90:10", "--y", "x0=-30:9:10"], "leaves the dome's travel"),
        (["--x", "dp0=0:90", "--y", "x0=-9:9:10"], "--x: expected VAR=LO:HI:N"),
        (
            ["sequencer", "--x", "p(nowhere)=0:50:5", "--y", "x(v1)=-9:0:5"],
            "--x: the circuit has no state 'p(nowhere)'",
        ),
        (["sequencer", "--x", "p(chamber)=0:50:5", "--y", "x(v1)=-9:0:5", "--qin", "3"], "--qin: not applicable"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, needle, tmp_path):
    out = tmp_path / "out"
    r = _cli(*args, "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.compiled
def test_cli_writes_json_and_png(tmp_path):
    out = tmp_path / "map"
    r = _cli(
        "--model",
        "modified",
        "--qin",
        "15",
        "--x",
        "dp0=10:80:4",
        "--y",
        "x0=-6:6:3",
        "--no-separatrix",
        "--out",
        str(out),
        "--json",
    )
    assert r.returncode == 0, r.stderr
    printed = json.loads(r.stdout)
    saved = json.loads((out / "basins.json").read_text())
    assert printed == saved
    assert np.array(saved["cells"]).shape == (3, 4)
    assert sum(a["cells"] for a in saved["attractors"]) + saved["counts"]["unsettled"] + saved["counts"]["failed"] == 12
    assert (out / "basins.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == ["basins.json", "basins.png"]


@pytest.mark.compiled
def test_ctrl_c_exits_130_and_writes_nothing(tmp_path, cli_child):
    out = tmp_path / "map"
    argv = ["analyze", "basins", "--model", "modified", "--qin", "15", "--x", "dp0=0:90:1000"]
    argv += ["--y", "x0=-9.2:12.9:1000", "--out", str(out)]
    # on a terminal the map of a million cells (minutes) draws its bar once its cells run: the
    # sign that the imports, the compiled code and the steady states are done (conftest.CliChild)
    child = cli_child(argv, terminal=True)
    child.wait_for("basins:")
    child.proc.send_signal(signal.SIGINT)
    status, _, stderr = child.finish(timeout_s=60)
    assert status == 130, stderr
    assert stderr == ["analog: interrupted"]  # the bar cleared, this line left
    assert not out.exists()


@pytest.mark.compiled
def test_the_map_reports_the_fraction_of_its_cells_run():
    seen: list[float] = []
    single_valve_basins(FIG13, DP0, X0, duration_s=20.0, separatrix=False, progress=seen.append)
    # the pilot's cells and then the rest's, as one fraction of the whole grid
    assert len(seen) >= 2 and seen == sorted(seen) and 0.0 < seen[0] < 1.0, seen
    assert seen[-1] == 1.0


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.compiled
@pytest.mark.parametrize(
    "flag, terminal, drawn",
    [([], True, True), (["--no-progress"], True, False), ([], False, False), (["--progress"], False, True)],
)
def test_the_bar_is_drawn_on_a_terminal_or_with_progress(flag, terminal, drawn, monkeypatch, capsys):
    from analog.cli.common import RunBar
    from analog.cli.main import main

    stderr = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr(sys, "stderr", stderr)
    monkeypatch.setattr(RunBar, "DELAY_S", 0.0)  # drawn at once: the map is short
    argv = ["analyze", "basins", "--model", "modified", "--qin", "15", "--x", "dp0=0:90:4", "--y", "x0=-9.2:12.9:3"]
    assert main([*argv, "--no-separatrix", *flag]) == 0
    assert ("basins:" in stderr.getvalue()) == drawn, stderr.getvalue()
    assert "unsettled:" in capsys.readouterr().out  # the map itself printed either way


@pytest.mark.compiled
def test_circuit_map_tells_attractors_apart_by_state():
    """A circuit of two valves (the sequencer scene): every settled cell's attractor is a
    stable steady state of ``circuit_equilibria`` or a cycle named by both valves' modes, and a
    scipy transient from a steady cell ends at that steady state."""
    from analog.analysis.basins import basins
    from analog.analysis.circuit_settling import AT_KPA, AT_MM, started_at
    from analog.backends.ode.assemble import assemble
    from analog.backends.simulate import simulate
    from analog.scenes.scene import load_scene

    scene = load_scene("sequencer")
    res = basins(
        scene.circuit,
        Axis("p(chamber)", 0.0, 80.0, 5),
        Axis("x(v1)", -9.2, 9.2, 4, "y"),
        scene.duration_s,
        scene.duration_s,
    )
    assert res.valve_names == ("v1", "v2")
    assert all(len(a.modes) == 2 for a in res.attractors)
    assert not np.any(res.cells == FAILED)
    xs, ys = res.x.values, res.y.values
    names = list(res.state_names)
    y_start = assemble(scene.circuit).y0.copy()
    from analog.results.metrics import compute_metrics

    for k, a in enumerate(res.attractors):
        cells = [(i, j) for (i, j), c in np.ndenumerate(res.cells) if c == k][:2]
        for i, j in cells:
            y = y_start.copy()
            y[names.index("p(chamber)")], y[names.index("x(v1)")] = xs[j], ys[i]
            run = simulate(
                started_at(scene.circuit, names, y),
                2 * scene.duration_s,
                "scipy",
                saves=sorted(set(scene.circuit.default_saves()) | set(names)),
            )
            assert run.ok, run.message
            if a.kind == "steady":
                end = np.array([run.traces[n][-1] for n in names])
                is_p = np.array([n.startswith("p(") for n in names])
                gap = np.abs(end - np.array(a.state))
                assert np.all(gap[is_p] < 10 * AT_KPA) and np.all(gap[~is_p] < 10 * AT_MM), (xs[j], ys[i], end)
            else:
                modes = tuple(
                    compute_metrics(run.valve(v), scene.circuit.element(v).valve).mode for v in res.valve_names
                )
                assert modes == a.modes, (xs[j], ys[i], modes, a)

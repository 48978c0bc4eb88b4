"""Numerical continuation: the core on normal forms, the single valve against the paper's closed
forms (Eq. 35's b_min is the Hopf curve; Eq. 38's Q-_reg is where the regulation branch reaches
x_open; the folds of Eq. 19), a composed circuit against an independent root search, and the
command line's refusals."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import numpy as np
import pytest

from analog.analysis.continuation import core
from analog.analysis.continuation.lyapunov import first_lyapunov
from analog.analysis.continuation.run import continue_circuit, continue_single_valve
from analog.model.params import ValveSystem, preset


class FoldNormalForm:
    """x' = λ - x²: a fold at λ = 0, x = 0."""

    scale = np.ones(2)
    residual_tol = 1e-12

    def residual(self, u):
        return np.array([u[1] - u[0] ** 2])

    def jacobian(self, u):
        return np.array([[-2 * u[0], 1.0]])

    def tests(self, u, t):
        return {"LP": float(t[-1])}


def test_the_core_locates_the_fold_of_the_normal_form_exactly():
    tr = core.trace(
        FoldNormalForm(),
        np.array([1.0, 1.0]),
        np.array([0.0, -1.0]),
        core.Settings(max_points=200),
        stop=lambda p: "out" if p.u[1] > 1.0 else None,
    )
    folds = [s for s in tr.special if s.test == "LP"]
    assert len(folds) == 1
    x, lam = folds[0].point.u
    assert abs(lam) < 1e-12 and abs(x) < 1e-6
    # every point lies on the curve, and the trace came back up the other side
    assert max(abs(p.u[1] - p.u[0] ** 2) for p in tr.points) < 1e-12
    assert tr.points[-1].u[0] < 0 and tr.status == "done"


@pytest.mark.parametrize("sigma", [-1.0, 0.5])
def test_the_first_lyapunov_coefficient_of_the_hopf_normal_form_is_twice_its_cubic_coefficient(sigma):
    # x' = -y + s x (x² + y²), y' = x + s y (x² + y²), i.e. z' = i z + s z|z|² in z = x + i y:
    # with Kuznetsov's normalisation <q, q> = 1 (q = (1, -i)/sqrt 2, where z = x + i y has
    # |q|² = 1/2) the formula gives l1 = 2 s, ω = 1
    a = np.array([[0.0, -1.0], [1.0, 0.0]])
    second = np.zeros((2, 2, 2))
    third = np.zeros((2, 2, 2, 2))
    third[0, 0, 0, 0] = 6 * sigma
    for idx in ((0, 0, 1, 1), (0, 1, 0, 1), (0, 1, 1, 0)):
        third[idx] = 2 * sigma
    third[1, 1, 1, 1] = 6 * sigma
    for idx in ((1, 0, 0, 1), (1, 0, 1, 0), (1, 1, 0, 0)):
        third[idx] = 2 * sigma
    l1, omega = first_lyapunov(a, second, third)
    assert omega == pytest.approx(1.0) and l1 == pytest.approx(2 * sigma, rel=1e-12)


@pytest.fixture(scope="module")
def hopf_curve():
    system = ValveSystem(preset("initial", psi_per_mm=10.0), 15.0)
    return continue_single_valve(system, "damping", 1.0, 1e5, param2="q_in_slpm", lo2=2.0, hi2=30.0)


def test_the_single_valves_hopf_curve_is_eq35s_minimum_damping(hopf_curve):
    from analog.analysis.stability import min_damping_at

    (curve,) = [b for b in hopf_curve.branches if b.kind == "hopf"]
    valve = preset("initial", psi_per_mm=10.0)
    hopf = [p for p in curve.points if not p["neutral_saddle"]]
    regulation = [p for p in hopf if p["state"]["x(valve)"] < 2.0]  # up to the Q+ fold at 1.52 mm
    worst = max(
        abs(min_damping_at(ValveSystem(valve, p["q_in_slpm"]), p["state"]["x(valve)"]) - p["damping"]) / p["damping"]
        for p in regulation
    )
    assert worst < 1e-6
    q = sorted(p["q_in_slpm"] for p in regulation)
    assert q[0] == pytest.approx(2.0, abs=1e-9)
    # continuous: no gap above 2 % of the inflow range between neighbouring points
    assert max(np.diff(q)) <= 0.02 * (30.0 - 2.0) + 1e-9
    # the regulation branch's Hopf curve ends where it meets the Q+ fold (Bogdanov-Takens)
    from analog.model.modes import folds

    bt = sorted(s["q_in_slpm"] for s in curve.special if s["type"] == "BT")
    assert bt[-1] == pytest.approx(folds(valve).q_plus_slpm, rel=1e-7)
    # ... and it goes on, past the neutral saddles between the folds, as the Hopf curve of the
    # fully open branch from the second Bogdanov-Takens point at the Q- fold
    assert bt[0] == pytest.approx(folds(valve).q_minus_slpm, rel=1e-7)
    assert any(p["neutral_saddle"] for p in curve.points)
    assert any(not p["neutral_saddle"] and p["state"]["x(valve)"] > folds(valve).x_minus_mm for p in curve.points)


def test_the_hopf_point_in_damping_is_supercritical_at_the_papers_inflow(hopf_curve):
    (h,) = [s for b in hopf_curve.branches if b.kind == "equilibrium" for s in b.special if s["type"] == "H"]
    assert h["damping"] == pytest.approx(1240.008, rel=1e-5)
    assert h["kind"] == "supercritical" and h["l1"] == pytest.approx(-1.18e-4, rel=0.01)


@pytest.mark.parametrize("model, damping, q_hopf", [("initial", 20.0, 18.418), ("modified", 5.0, 20.464)])
def test_the_hopf_point_on_the_fully_open_branch_is_found_with_its_kind(model, damping, q_hopf):
    run = continue_single_valve(ValveSystem(preset(model, damping=damping), 15.0), "qin", 1.0, 40.0)
    (eq,) = run.branches
    q_minus, x_minus = min((s["q_in_slpm"], s["state"]["x(valve)"]) for s in eq.special if s["type"] == "LP")
    beyond = [s for s in eq.special if s["type"] == "H" and s["state"]["x(valve)"] > x_minus]
    assert len(beyond) == 1
    assert beyond[0]["q_in_slpm"] == pytest.approx(q_hopf, abs=1e-3)
    assert beyond[0]["kind"] == "subcritical" and beyond[0]["l1"] > 0
    # on the open branch past the fold: the equilibrium there is unstable below the Hopf point
    below = [
        p
        for p in eq.points
        if q_minus < p["q_in_slpm"] < beyond[0]["q_in_slpm"]
        and p["state"]["x(valve)"] > beyond[0]["state"]["x(valve)"] - 0.2
    ]
    assert below and not any(p["stable"] for p in below if p["state"]["x(valve)"] < beyond[0]["state"]["x(valve)"])


def test_the_folds_are_those_of_eq19():
    from analog.model.modes import folds

    valve = preset("initial")
    run = continue_single_valve(ValveSystem(valve, 15.0), "qin", 1.0, 40.0)
    lp = sorted(s["q_in_slpm"] for s in run.branches[0].special if s["type"] == "LP")
    f = folds(valve)
    assert lp == pytest.approx([f.q_minus_slpm, f.q_plus_slpm], rel=1e-8)


def test_the_regulation_branch_ends_at_x_open_at_eq38s_inflow():
    # Eq. 38: Q-_reg = 17.413 rho SLPM for Table 2; the modified spring jumps at x_open, so no
    # equilibrium continues on the closed side
    run = continue_single_valve(ValveSystem(preset("modified", rho=0.5), 15.0), "qin", 1.0, 40.0)
    (beb,) = run.special("BEB")
    assert beb["q_in_slpm"] == pytest.approx(17.413 * 0.5, rel=1e-4)
    assert beb["continues"] is False and beb["state"]["x(valve)"] == pytest.approx(preset("modified").x_open_mm)


def test_a_composed_circuit_is_traced_and_agrees_with_an_independent_root_search():
    from analog.analysis.circuit_equilibria import steady_states
    from analog.backends.ode.assemble import assemble
    from analog.circuit.parameters import with_value
    from analog.scenes.scene import load_scene

    scene = load_scene("sequencer")
    run = continue_circuit(scene.circuit, "qin__q_slpm", 2.0, 20.0, t_s=scene.duration_s)
    assert run.status == "done"
    states = [b for b in run.branches if b.kind == "equilibrium"]
    assert states
    # at Q_in = 10 the traced branches and a fresh root search find the same steady states
    found, _ = steady_states(assemble(with_value(scene.circuit, "qin__q_slpm", 10.0)), scene.duration_s)
    names = list(states[0].points[0]["state"])
    for st in found:
        near = [p for b in states for p in b.points if abs(p["qin__q_slpm"] - 10.0) < 0.5]
        best = min(max(abs(p["state"][n] - y) for n, y in zip(names, st.y)) for p in near)
        assert best < 1.0, st
    # the fold and Hopf points of every valve open lie at the single valve's Q- fold (each valve
    # passes the whole inflow at a steady state)
    lps = [s["qin__q_slpm"] for s in run.special("LP")]
    assert lps and all(abs(q - 18.38948) < 1e-4 for q in lps)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--param", "bogus", "--from", "1", "--to", "2"], "unknown parameter 'bogus'"),
        (["--param", "damping", "--from", "5", "--to", "1"], "from < to"),
        (["--param", "damping", "--from", "1", "--to", "10", "--param2", "qin"], "needs --from2 and --to2"),
        (
            ["--param", "damping", "--from", "1", "--to", "10", "--param2", "damping", "--from2", "1", "--to2", "2"],
            "same parameter",
        ),
        (["sequencer", "--param", "v1__x0_mm", "--from", "1", "--to", "2"], "does not enter the circuit's laws"),
        (["sequencer", "--param", "v1__damping", "--from", "1", "--to", "2", "--qin", "3"], "without a CIRCUIT"),
        (["--param", "damping", "--from", "-1", "--to", "2"], "damping"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, message):
    proc = subprocess.run(
        [sys.executable, "-m", "analog.cli.main", "analyze", "continuation", *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr


def test_ctrl_c_keeps_the_branches_traced_so_far(tmp_path, cli_child):
    out = tmp_path / "run"
    argv = ["analyze", "continuation", "--param", "qin", "--from", "1", "--to", "40", "--max-step", "0.0005"]
    argv += ["--max-points", "1000000", "--out", str(out), "--json"]
    # steps of 1e-5 of the range: the trace runs for minutes. It prints nothing and writes its
    # files at the end only, so the sign is the corrector's first return: the trace has a point
    child = cli_child(argv, mark="analog.analysis.continuation.core:correct")
    child.wait_for_mark()
    child.proc.send_signal(signal.SIGINT)
    status, _, stderr = child.finish(timeout_s=120)
    assert status == 130, stderr
    assert "interrupted" in stderr[-1] and "Traceback" not in "\n".join(stderr)
    saved = json.loads((out / "continuation.json").read_text())
    assert saved["status"] == "interrupted" and saved["branches"] and saved["branches"][0]["points"]
    assert (out / "continuation.png").stat().st_size > 0
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_the_cusp_of_the_fold_curve_is_psi_cusp():
    # the two folds of Eq. 19 meet in (Q_in, psi) at psi_cusp: the fold curve's CP against the
    # design module's own search for it (Table 1's c_i, s_inf kept)
    from analog.analysis.design import psi_cusp

    valve = preset("initial")
    run = continue_single_valve(ValveSystem(valve, 15.0), "qin", 1.0, 40.0, param2="psi", lo2=0.1, hi2=10.0)
    (cp,) = run.special("CP")
    psi = cp["psi_per_mm"]
    assert psi == pytest.approx(psi_cusp(valve), rel=1e-4)  # the bisection's own tolerance
    # tighter than that bisection: a fine scan of dQ_eq/dx near the cusp's x finds the two folds
    # (a falling stretch) 1e-5 above the located psi and none 1e-5 below
    from analog.model.modes import _slopes

    xs = np.linspace(cp["state"]["x(valve)"] - 0.1, cp["state"]["x(valve)"] + 0.1, 200001)
    assert (_slopes(preset("initial", psi_per_mm=psi * (1 + 1e-5)), xs) < 0).any()
    assert not (_slopes(preset("initial", psi_per_mm=psi * (1 - 1e-5)), xs) < 0).any()
    assert all(b.status in ("ended", "done") for b in run.branches)


@pytest.fixture(scope="module")
def modified_cycles():
    return continue_single_valve(ValveSystem(preset("modified"), 15.0), "damping", 20.0, 400.0, cycles=True)


def _closes_late(damping: float, duration_s: float = 60.0) -> bool:
    """A compiled transient of the modified valve from the closed start: does the dome still
    cross x_open (downwards) in the second half of the run?"""
    from analog.analysis.continuation.run import single_valve_family_circuit
    from analog.analysis.shooting import ShootingProblem
    from analog.circuit.parameters import with_value

    circuit = with_value(single_valve_family_circuit(ValveSystem(preset("modified"), 15.0)), "valve__damping", damping)
    sh = ShootingProblem(circuit)
    t, y = sh.run(np.array([0.0, -preset("modified").h0_mm]), duration_s)
    x = y[1][t > duration_s / 2]
    xo = preset("modified").x_open_mm
    return bool(np.any((x[:-1] > xo) & (x[1:] <= xo)))


@pytest.mark.compiled
def test_the_stable_cycle_ends_where_it_grazes_x_open_and_transients_agree(modified_cycles):
    (cycle,) = [b for b in modified_cycles.branches if b.kind == "cycle"]
    assert cycle.points[0]["period_s"] == pytest.approx(0.49460, abs=1e-5)  # the paper's cycle at b = 20
    assert all(p["stable"] for p in cycle.points)
    (gr,) = [s for s in cycle.special if s["type"] == "GR"]
    assert cycle.status == "ended" and "grazing" in cycle.message
    b_star = gr["damping"]
    assert 200 < b_star < 240  # the paper: "b ≈ 220"
    # the closing crossing turns tangent: the dome reaches x_open ever more slowly
    speeds = [p["approach_speed_mm_s"]["valve"] for p in cycle.points]
    assert speeds[-1] < 1e-3 * speeds[0]
    # transients (compiled, with the grazing detection) oscillate just below and settle just above
    assert _closes_late(b_star * (1 - 1e-4))
    assert not _closes_late(b_star * (1 + 1e-4))


@pytest.mark.compiled
def test_the_cycle_branch_starts_on_the_papers_oscillator():
    run = continue_single_valve(ValveSystem(preset("initial"), 4.0), "qin", 4.0, 4.5, cycles=True)
    (cycle,) = [b for b in run.branches if b.kind == "cycle"]
    assert cycle.points[0]["period_s"] == pytest.approx(1.1969773, rel=1e-6)  # DOP853 rtol 1e-13 reference
    assert cycle.status == "done" and cycle.points[-1]["q_in_slpm"] >= 4.5 - 1e-9

"""Branches of cycles born at Hopf points (``analysis/continuation/hopf_cycles.py``): the period
tends to 2π/ω and the amplitude grows like the square root of the distance to the Hopf point
as the normal form with l1 says, the stability follows l1's sign, the supercritical branch of
the initial model ends where its cycle grazes x_open, and an unstable cycle is a cycle of the
field by an independent integration (scipy, backward in time, where a repelling cycle of a
2-state system attracts)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from analog.analysis.continuation import core
from analog.analysis.continuation.equilibria import trace_equilibria
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hopf_cycles import (
    SEED_AMPLITUDE,
    HopfCycle,
    _first_cycle,
    hopf_cycle_branches,
    hopf_seed,
)
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.run import single_valve_family_circuit, single_valve_parameter
from analog.circuit.parameters import with_value
from analog.model.params import ValveSystem, preset

# the cycles' segments run in the compiled variational integrator (its code is cached on disk)
pytestmark = pytest.mark.compiled


def _equilibria(model: str, qin: float, damping: float, param: str, lo: float, hi: float, **valve):
    circuit = with_value(
        single_valve_family_circuit(ValveSystem(preset(model, **valve), qin)), "valve__damping", damping
    )
    name, label = single_valve_parameter(param)
    family = Family(circuit, [name], 0.0, [lo])
    return trace_equilibria(family, Axis.of(name, label, lo, hi), core.Settings()), label


def _hopf(segments):
    (seg, loc) = [(s, loc) for s in segments for loc in s.trace.special if loc.test == "H"][0]
    return seg.problem, loc.point.u


@pytest.fixture(scope="module")
def supercritical():
    """The initial model at ψ = 10, Q_in = 15: the Hopf point in damping at b = 1240.008."""
    segments, label = _equilibria("initial", 15.0, 20.0, "damping", 10.0, 1e4, psi_per_mm=10.0)
    (branch,) = hopf_cycle_branches(segments, core.Settings(), [label])
    return segments, branch


@pytest.fixture(scope="module")
def subcritical():
    """The initial model at b = 20 in Q_in: the subcritical Hopf point of the fully open branch."""
    segments, label = _equilibria("initial", 15.0, 20.0, "qin", 17.5, 19.5)
    # the branch's start (its multiplier passes 3 by then); the whole branch: the slow test below
    (branch,) = hopf_cycle_branches(segments, core.Settings(max_points=30), [label])
    return segments, branch


def test_the_period_tends_to_two_pi_over_omega_at_the_hopf_point(supercritical):
    _, br = supercritical
    (h,) = [s for s in br.special if s["type"] == "H"]
    assert h["damping"] == pytest.approx(1240.008, abs=1e-3) and h["l1"] < 0
    assert h["period_s"] == pytest.approx(2 * math.pi / h["omega_rad_s"], rel=1e-15)
    first = br.points[0]
    assert first["amplitude"] == pytest.approx(SEED_AMPLITUDE, rel=1e-2)
    # T = 2π/ω + O(a²): at a = 1e-3 within 1e-8, and the next points' departures shrink with a²
    assert abs(first["period_s"] / h["period_s"] - 1) < 1e-8
    departures = [(p["period_s"] - h["period_s"]) / p["amplitude"] ** 2 for p in br.points[1:4]]
    assert max(departures) / min(departures) < 1.2


def test_the_amplitude_grows_as_the_normal_form_says(supercritical):
    """Cycles at fixed amplitudes a and 2a: Δμ(2a) / Δμ(a) = 4, and Δμ = −ω l1 r² / α' with
    y ≈ y_H + 2 r Re(q e^{iθ}) (Kuznetsov's l1, ⟨q, q⟩ = 1)."""
    segments, _ = supercritical
    problem, u_h = _hopf(segments)
    seed = hopf_seed(problem, u_h)
    q, n = seed["q"], problem.n
    cycle = HopfCycle(
        problem.family,
        problem.branches,
        problem.axis,
        problem.fixed,
        u_h[:n],
        q.imag / np.linalg.norm(q.imag),
        2 * math.pi / seed["omega"],
    )
    direction = q.real / np.linalg.norm(q.real)
    shifts = []
    for r in (0.005, 0.01):
        guess = cycle.unknowns(u_h[:n] + 2 * r * q.real, 2 * math.pi / seed["omega"], float(u_h[-1]))
        u = _first_cycle(cycle, guess, direction, 2 * r * float(np.linalg.norm(q.real)))
        assert u is not None
        shifts.append(float(u[-1] - u_h[-1]))
        predicted = -seed["omega"] * seed["l1"] * r * r / seed["alpha_prime"]
        assert shifts[-1] == pytest.approx(predicted, rel=0.02)
    assert shifts[1] / shifts[0] == pytest.approx(4.0, rel=0.01)


def test_a_supercritical_hopf_gives_a_stable_branch_that_ends_grazing_x_open(supercritical):
    _, br = supercritical
    assert all(p["stable"] for p in br.points)
    assert all(abs(p["multipliers"][0][0]) < 1 for p in br.points)
    (gr,) = [s for s in br.special if s["type"] == "GR"]
    assert br.status == "ended" and "grazing" in br.message
    assert 1215 < gr["damping"] < 1216
    # an independent integration of the grazing cycle (scipy) touches x_open and stays above it
    valve = preset("initial", psi_per_mm=10.0)
    segments, _ = supercritical
    family = segments[0].problem.family
    f, _, _ = family.field_at(("open",), [gr["damping"]])
    y0 = np.array([gr["state"][k] for k in family.state_names])
    sol = solve_ivp(
        lambda t, y: f(y), (0, gr["period_s"]), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True
    )
    x = sol.sol(np.linspace(0, gr["period_s"], 20001))[1]
    assert x.min() - valve.x_open_mm == pytest.approx(0.0, abs=1e-6)
    assert np.max(np.abs(sol.y[:, -1] - y0)) < 1e-7


def test_a_subcritical_hopf_gives_an_unstable_branch(subcritical):
    _, br = subcritical
    (h,) = [s for s in br.special if s["type"] == "H"]
    assert h["l1"] > 0 and h["kind"] == "subcritical"
    assert h["q_in_slpm"] == pytest.approx(18.4182, abs=1e-4)  # docs/continuation.md's open-branch Hopf
    assert not any(p["stable"] for p in br.points)
    assert all(p["multipliers"][0][0] > 1 for p in br.points)
    # the unstable cycle exists where the open equilibrium is stable: above the Hopf point
    assert all(p["q_in_slpm"] > h["q_in_slpm"] for p in br.points)


def _section_periods(f, y0, normal, point, t_end, sign):
    """Return times to the section n·(y − point) = 0 of dy/dt = sign·f(y) from y0 (scipy DOP853)."""

    def event(t, y):
        return float(np.dot(normal, y - point))

    event.direction = -1.0 * sign  # the cycle crosses along −Im q in forward time

    sol = solve_ivp(lambda t, y: sign * f(y), (0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12, events=event)
    return np.diff(sol.t_events[0]), sol.y_events[0]


def test_an_unstable_cycle_attracts_backward_in_time_with_the_same_period(subcritical):
    """A repelling cycle of a 2-state system attracts in reverse time: scipy integrates −f from
    a start off the cycle, and the return times to the section converge to the continued period."""
    segments, br = subcritical
    family = segments[0].problem.family
    point = [p for p in br.points if p["multipliers"][0][0] > 2.0][0]
    f, _, _ = family.field_at(("open",), [point["q_in_slpm"]])
    y1 = np.array([point["state"][k] for k in family.state_names])
    problem, u_h = _hopf(segments)
    q = hopf_seed(problem, u_h)["q"]
    normal = q.imag / np.linalg.norm(q.imag)
    # start 1 % of the cycle's amplitude inside it: backwards it spirals out onto the cycle
    start = y1 + 0.01 * point["amplitude"] * (u_h[: family.n] - y1) / np.linalg.norm(u_h[: family.n] - y1)
    periods, crossings = _section_periods(f, start, normal, u_h[: family.n], 40 * point["period_s"], -1.0)
    assert len(periods) > 30
    assert periods[-1] == pytest.approx(point["period_s"], rel=1e-6)
    assert np.max(np.abs(crossings[-1] - y1)) < 1e-5


@pytest.mark.slow  # about 1 min: the whole runs, with the transients' branches
def test_the_hopf_branch_meets_the_transients_branch_at_the_grazing_and_the_unstable_one_ends_homoclinic():
    from analog.analysis.continuation.run import continue_single_valve

    run = continue_single_valve(
        ValveSystem(preset("initial", psi_per_mm=10.0), 15.0), "damping", 10.0, 1e4, cycles=True
    )
    born = [b for b in run.branches if b.kind == "cycle" and any(s["type"] == "H" for s in b.special)]
    (br,) = born
    (gr,) = [s for s in br.special if s["type"] == "GR"]
    # the branch continued from the transient at b = 20 on its switching sequence reaches the same cycle
    assert "meets" in gr and "meets the branch" in br.message
    assert gr["meets"]["damping"] == pytest.approx(gr["damping"], rel=1e-9)
    assert gr["meets"]["period_s"] == pytest.approx(gr["period_s"], rel=1e-9)
    run = continue_single_valve(ValveSystem(preset("initial"), 15.0), "qin", 17.5, 19.5, cycles=True)
    (br,) = [b for b in run.branches if b.kind == "cycle" and any(s["type"] == "H" for s in b.special)]
    assert "homoclinic" in br.message and "saddle" in br.message
    assert br.points[-1]["period_s"] > 2 * br.points[0]["period_s"]

"""Cycles continued on their switching sequence, their grazing points and grazing curves
(``analysis/continuation/hybrid.py``, ``segment_cycles.py``), against independent computations:
the monodromy against finite differences of the compiled kernel's flow map, the grazing point
against bisection on transients (``bifurcation.cycle_fold``, with the kernel's grazing search),
and the grazing curve in two parameters against the same bisection at another inflow."""

import numpy as np
import pytest

from analog.analysis.continuation import core
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hybrid import HybridCycle, segments_of, slowest_crossing
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.run import continue_single_valve, single_valve_family_circuit
from analog.circuit.parameters import with_value
from analog.model.params import ValveSystem, preset

pytestmark = pytest.mark.compiled  # the first cycle comes from the compiled kernel's transient


def _cycle(rho: float, damping: float, q_in: float = 15.0, names=("valve__damping",)):
    """(family, segments, starts, durations, period) of the stable cycle from a transient."""
    from analog.analysis.periodic_orbit import periodic_orbit
    from analog.analysis.shooting import ShootingProblem

    circuit = with_value(
        single_valve_family_circuit(ValveSystem(preset("modified", rho=rho), q_in)), "valve__damping", damping
    )
    orbit = periodic_orbit(circuit, transient_s=60.0)
    assert orbit.status == "ok"
    sh = ShootingProblem(circuit)
    t, y = sh.run(np.array([orbit.state[n] for n in sh.state_names]), orbit.period_s)
    fam = Family(circuit, list(names))
    segs, starts, durations = segments_of(fam, t, y, list(fam.start))
    return fam, segs, starts, durations, orbit.period_s, sh


def test_the_segments_reproduce_the_kernels_cycle_and_its_monodromy():
    fam, segs, starts, durations, period, sh = _cycle(0.0, 100.0)
    assert [s.branches for s in segs] == [("closed",), ("open",)]  # one closing, one opening per period
    ax = Axis.of("valve__damping", "damping", 20.0, 400.0)
    problem = HybridCycle(fam, segs, [ax], [], None, period)
    u = core.newton(problem, np.concatenate([*starts, durations, [ax.mu(100.0)]]))
    assert u is not None
    assert problem.period(u) == pytest.approx(period, rel=1e-7)  # the kernel's Newton at rtol 1e-11
    # the monodromy from the variational equations and the saltation matrices against central
    # differences of the kernel's flow map over one period (it switches at x_open itself), from
    # a point inside the first segment (on x_open itself a difference would mix both sides):
    # M_mid = Φ(τ) M Φ(τ)^-1 with Φ(τ) the first segment's variation over τ
    from analog.analysis.continuation.hybrid import segment_flow

    y0, T = problem.states(u)[0], problem.period(u)
    tau = 0.5 * float(problem.durations(u)[0])
    y_mid, phi_tau, _, _ = segment_flow(fam, segs[0], y0, tau, [100.0], [1.0])
    m_mid = phi_tau @ problem.monodromy(u) @ np.linalg.inv(phi_tau)
    h = 1e-5 * np.array([1.0, 0.01])  # 10 Pa, 0.1 um
    fd = np.column_stack(
        [(sh.end_state(y_mid + e, T) - sh.end_state(y_mid - e, T)) / (2 * e.sum()) for e in np.diag(h)]
    )
    assert np.allclose(m_mid, fd, rtol=1e-4, atol=1e-5)
    # the multiplier along the flow is 1: the flow direction is M's eigenvector
    flow = fam.rates(segs[0].branches, y_mid, [100.0])
    assert np.allclose(m_mid @ flow, flow, rtol=1e-6, atol=1e-6 * np.abs(flow).max())


@pytest.mark.slow  # about 3 min: a whole branch and a bisection on transients
def test_at_rho_one_half_the_stable_cycle_ends_in_a_smooth_fold_just_past_a_grazing():
    # rho = 0.5: the shooting continuation turned back at b = 206 without a multiplier at +1;
    # on its switching sequence the branch goes on to a fold of cycles (a multiplier at +1),
    # the bisected fold of docs/benchmarks/grazing_folds.md, and the unstable cycle beyond it
    # grazes x_open just below that damping, where the branch ends
    run = continue_single_valve(ValveSystem(preset("modified", rho=0.5), 15.0), "damping", 20.0, 400.0, cycles=True)
    (cycle,) = [b for b in run.branches if b.kind == "cycle"]
    (lpc,) = [s for s in cycle.special if s["type"] == "LPC"]
    (gr,) = [s for s in cycle.special if s["type"] == "GR"]
    assert cycle.status == "ended" and gr["valve"] == "valve"
    assert gr["approach_speed_mm_s"]["valve"] < 1e-9  # located where the crossing is tangent
    (mu,) = lpc["multipliers"]
    assert abs(complex(*mu) - 1) < 1e-3
    assert gr["damping"] < lpc["damping"]
    stable = [p["stable"] for p in cycle.points if p["damping"] < gr["damping"] - 1.0]
    assert stable and all(stable)
    from analog.analysis.bifurcation import cycle_fold

    b = cycle_fold(ValveSystem(preset("modified", rho=0.5), 15.0), "damping", 270.0, 290.0, rel_tol=1e-6)
    assert lpc["damping"] == pytest.approx(b, rel=2e-6)


def test_the_grazing_curve_passes_through_the_bisected_fold_at_another_inflow():
    # traced in (b, Q_in) from the grazing at 15 SLPM; solved at Q_in = 20 SLPM on the curve and
    # compared with bisection there
    fam, segs, starts, durations, period, _ = _cycle(0.0, 215.0, names=("valve__damping", "in__q_slpm"))
    ax, ax2 = Axis.of("valve__damping", "damping", 20.0, 1000.0), Axis.of("in__q_slpm", "q_in_slpm", 8.0, 24.0)
    g = slowest_crossing(fam, segs, starts, [215.0, 15.0])
    one = HybridCycle(fam, segs, [ax], [15.0], g, period)  # square: the grazing point at 15 SLPM
    u = np.concatenate([*starts, durations, [ax.mu(215.0)]])
    for _ in range(20):
        du = np.linalg.solve(one.jacobian(u), -one.residual(u))
        u = u + du
        if np.max(np.abs(du / one.scale)) < 1e-11:
            break
    assert ax.value(u[-1]) == pytest.approx(218.6533, abs=1e-4)  # docs/benchmarks/grazing_folds.md
    curve = HybridCycle(fam, segs, [ax, ax2], [], g, period)
    tr = core.trace(
        curve,
        np.append(u, 15.0),
        np.eye(len(u) + 1)[-1],
        core.Settings(max_points=60),
        stop=lambda p: "past 20" if p.u[-1] > 20.0 else None,
    )
    seen = [p.u for p in tr.points]
    assert seen[-1][-1] > 20.0
    # the point of the curve at Q_in = 20 exactly: Newton with Q_in held
    near = min(seen, key=lambda v: abs(v[-1] - 20.0))
    at20 = core.newton(curve, np.append(near[:-1], 20.0), fixed=-1)
    assert at20 is not None
    from analog.analysis.bifurcation import cycle_fold

    b20 = cycle_fold(ValveSystem(preset("modified"), 20.0), "damping", 60.0, 100.0, rel_tol=1e-6)
    assert ax.value(at20[-2]) == pytest.approx(b20, rel=3e-6)
    # no gap above 2 % of the inflow range between points of the curve
    q = np.array([v[-1] for v in seen])
    assert np.max(np.abs(np.diff(q))) <= 0.02 * (24.0 - 8.0)


def test_the_fold_of_cycles_is_traced_in_two_parameters_with_its_multiplier_at_one():
    # from the fold at 15 SLPM (rho = 0) a few steps of the fold curve in (b, Q_in) towards lower
    # inflow: the cycle's own multiplier (monodromy with the saltations, not the bordered
    # condition the curve solves) is +1 at every point, and at Q_in = 14.5 the curve's damping
    # is the bisected fold there
    from analog.analysis.continuation.hybrid import FoldOfCycles
    from analog.analysis.continuation.segment_cycles import trace_segment_cycle

    fam, segs, starts, durations, period, _ = _cycle(0.0, 215.0, names=("valve__damping", "in__q_slpm"))
    ax, ax2 = Axis.of("valve__damping", "damping", 20.0, 1000.0), Axis.of("in__q_slpm", "q_in_slpm", 8.0, 24.0)
    _, found = trace_segment_cycle(
        fam, ax, segs, starts, durations, period, core.Settings(), [15.0], 1.0, ["damping", "q_in_slpm"]
    )
    ((problem, _, u),) = [f for f in found if f[1] == "LPC"]
    fold = FoldOfCycles(fam, segs, [ax, ax2], [], problem.period(u), np.append(u, 15.0))
    tr = core.trace(
        fold,
        np.append(u, 15.0),
        -np.eye(len(u) + 1)[-1],
        core.Settings(max_points=30),
        stop=lambda p: "below 14.5" if p.u[-1] < 14.5 else None,
    )
    assert tr.points[-1].u[-1] < 14.5
    for p in tr.points[::4]:
        # two states: det M is the product of the trivial multiplier 1 and the other one (the
        # eigenvalues of a matrix this close to a double 1 are accurate only to sqrt(eps))
        assert abs(np.linalg.det(fold.monodromy(p.u)) - 1) < 1e-6
    near = min((p.u for p in tr.points), key=lambda v: abs(v[-1] - 14.5))
    at = core.newton(fold, np.append(near[:-1], 14.5), fixed=-1)
    assert at is not None
    from analog.analysis.bifurcation import cycle_fold

    b = cycle_fold(ValveSystem(preset("modified"), 14.5), "damping", 215.0, 240.0, rel_tol=1e-6)
    assert ax.value(at[-2]) == pytest.approx(b, rel=2e-6)

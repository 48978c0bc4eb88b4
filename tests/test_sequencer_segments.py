"""The sequencer's cycle (5 states, two valves) continued on its switching sequence
(``segment_cycles``), against shooting (``periodic_orbit``) and long transients: the same period
and multipliers, a corner collision passed onto the sequence that the transients find beyond it,
and the period doubling where the segments locate it."""

import numpy as np
import pytest

from analog.analysis.continuation import core
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hybrid import HybridCycle
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.segment_cycles import orbit_segments, trace_segment_cycle
from analog.analysis.periodic_orbit import periodic_orbit
from analog.analysis.shooting import ShootingProblem
from analog.backends.settings import CompiledSettings
from analog.circuit.parameters import with_value
from analog.scenes.scene import load_scene

pytestmark = pytest.mark.compiled  # the cycles come from the compiled kernel's transients

Q = "qin__q_slpm"


def _scene_at(q_slpm: float):
    scene = load_scene("sequencer")
    return scene, with_value(scene.circuit, Q, q_slpm)


def _segment_start(q_slpm: float):
    """(family, segments, starts, durations, shooting's orbit) of the stable cycle at q_slpm."""
    scene, circuit = _scene_at(q_slpm)
    orbit = periodic_orbit(circuit, transient_s=30.0, t_inputs_s=scene.duration_s)
    assert orbit.status == "ok"
    fam = Family(circuit, [Q], scene.duration_s, [q_slpm])
    segs, starts, durations = orbit_segments(
        fam, ShootingProblem(circuit, t_inputs_s=scene.duration_s), orbit, [q_slpm]
    )
    return fam, segs, starts, durations, orbit


def _v2_intervals(q_slpm: float, duration_s: float) -> np.ndarray:
    """The intervals (s) between v2's openings over a transient of duration_s from the scene's start."""
    scene, circuit = _scene_at(q_slpm)
    sh = ShootingProblem(circuit, t_inputs_s=scene.duration_s, settings=CompiledSettings(rtol=1e-11, atol=1e-13))
    t, y = sh.run(sh.y_start, duration_s)
    k, xo = sh.switch_index[1], sh.x_open_mm[1]
    up = [m for m in range(1, y.shape[1]) if y[k, m - 1] < xo <= y[k, m]]
    return np.diff(t[up])


@pytest.mark.parametrize(
    "q_slpm",
    # 4: the scene's; 8 and 16 on the sequences past the first and the second corner collision
    [4.0, pytest.param(8.0, marks=pytest.mark.slow), pytest.param(16.0, marks=pytest.mark.slow)],
)
def test_segments_and_shooting_give_the_sequencers_cycle_alike(q_slpm):
    # six segments (v1 opens twice, v2 once), the period to the shooting Newton's tolerance and
    # the multipliers (saltation monodromy against forward differences of the kernel's flow map)
    # to the differences' accuracy
    fam, segs, starts, durations, orbit = _segment_start(q_slpm)
    assert [s.ends_on for s in segs].count(1) == 2 and len(segs) == 6
    ax = Axis.of(Q, Q, 2.0, 20.0)
    problem = HybridCycle(fam, segs, [ax], [], None, orbit.period_s)
    u = core.newton(problem, np.concatenate([*starts, durations, [ax.mu(q_slpm)]]))
    assert u is not None
    assert problem.period(u) == pytest.approx(orbit.period_s, rel=1e-8)
    mine = sorted(problem.multipliers(u), key=lambda z: -abs(z))[:2]
    theirs = sorted(orbit.multipliers, key=lambda z: -abs(z))[:2]
    assert np.allclose(mine, theirs, atol=1e-6)
    if q_slpm == 4.0:
        assert abs(mine[0] - 0.4074) < 1e-3  # docs/continuation.md


def test_the_branch_passes_a_corner_collision_onto_the_sequence_the_transients_find():
    # upwards the segment between v1's closing and v2's opening shrinks to 0 at 4.752 SLPM; past
    # it v2 opens before v1 closes: at 4.8 SLPM the branch's cycle is the one that shooting finds
    # from a transient there
    fam, segs, starts, durations, orbit = _segment_start(4.7)
    br, _ = trace_segment_cycle(
        fam, Axis.of(Q, Q, 2.0, 4.8), segs, starts, durations, orbit.period_s, core.Settings(), [], 1.0, [Q]
    )
    assert br.status == "done"  # the end of the range
    (cc,) = br.special
    assert cc["type"] == "CC" and cc["valves"] == ["v1", "v2"]
    assert cc[Q] == pytest.approx(4.75195, abs=1e-5)  # docs/continuation.md
    # the multipliers are continuous through the corner (the initial model's field is continuous
    # across x_open, so the swapped crossings' saltations are the identity)
    assert np.allclose(cc["multipliers"], cc["multipliers_after"], atol=1e-9)
    assert br.points[-1][Q] == pytest.approx(4.8, abs=1e-9)
    _, _, _, _, past = _segment_start(4.8)
    assert br.points[-1]["period_s"] == pytest.approx(past.period_s, rel=1e-8)


@pytest.mark.slow  # about 50 s: the branch down to 2.4 SLPM and two transients of 1500 s
def test_the_stable_cycle_period_doubles_where_the_segments_locate_it():
    fam, segs, starts, durations, orbit = _segment_start(4.0)
    br, _ = trace_segment_cycle(
        fam, Axis.of(Q, Q, 2.4, 20.0), segs, starts, durations, orbit.period_s, core.Settings(), [], -1.0, [Q]
    )
    (pd,) = [s for s in br.special if s["type"] == "PD"]
    assert pd[Q] == pytest.approx(2.45128, abs=2e-5)  # docs/continuation.md
    assert abs(complex(*pd["multipliers"][0]) + 1) < 1e-6
    # above it the cycle is stable and has no multiplier near +1 (down to 2.51 SLPM a 1 stood in
    # for its leading 0.43 when the trivial multiplier was taken as the eigenvector most along
    # the flow: M is far from normal there)
    upper = [p for p in br.points if p[Q] > pd[Q] + 1e-3]
    assert upper and all(p["stable"] for p in upper)
    assert all(abs(complex(*z) - 1) > 0.1 for p in upper for z in p["multipliers"])
    # 1e-4 SLPM above it the transient settles on the cycle of one period; 1e-4 below it the
    # return map's second iterate: v2's openings alternate between two intervals
    above = _v2_intervals(pd[Q] + 1e-4, 1500.0)[-6:]
    below = _v2_intervals(pd[Q] - 1e-4, 1500.0)[-6:]
    assert np.ptp(above) < 1e-7
    assert abs(below[0] - below[1]) > 1e-2
    assert np.ptp(below[0::2]) < 1e-7 and np.ptp(below[1::2]) < 1e-7

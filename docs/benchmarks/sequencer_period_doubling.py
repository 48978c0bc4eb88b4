"""The sequencer's period doubling near 2.4513 SLPM: the segments' cycle against long transients.

For each inflow Q_in (SLPM) given on the command line: the cycle of the segment branch traced down
from the scene's 4 SLPM (``segment_cycles``; Newton with Q_in held), its period (s) and two
leading multipliers; and a transient of DURATION_S s from the scene's start (compiled kernel at
rtol 1e-11), with the intervals between v2's openings (s) as the return map: the ratio of its
successive steps while they are well above the integration noise (the return map's multiplier
where it converges to a fixed point), and the distinct intervals at its end (one: the cycle of one
period; two alternating: twice the period; more: ...). Prints a Markdown table.

    PYTHONPATH=. python3 docs/benchmarks/sequencer_period_doubling.py 2.47 2.4515 2.4514 2.4513 2.4512 2.4511 2.451 2.448
"""

from __future__ import annotations

import sys

import numpy as np

from analog.analysis.continuation import core
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hybrid import HybridCycle
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.segment_cycles import orbit_segments
from analog.analysis.periodic_orbit import periodic_orbit
from analog.analysis.shooting import ShootingProblem
from analog.backends.settings import CompiledSettings
from analog.circuit.parameters import with_value
from analog.scenes.scene import load_scene

Q = "qin__q_slpm"
DURATION_S = 1500.0
#: steps of the return map counted for its ratio: above the noise, below the nonlinear range (s)
STEP_BAND = (1e-7, 1e-3)


def segment_cycles(targets: list[float]) -> dict[float, tuple[float, list[complex]]]:
    """{Q_in: (period s, two leading multipliers)} along the branch from 4 SLPM downwards."""
    scene = load_scene("sequencer")
    circuit = with_value(scene.circuit, Q, 4.0)
    orbit = periodic_orbit(circuit, transient_s=30.0, t_inputs_s=scene.duration_s)
    fam = Family(circuit, [Q], scene.duration_s, [4.0])
    segs, starts, durs = orbit_segments(fam, ShootingProblem(circuit, t_inputs_s=scene.duration_s), orbit, [4.0])
    ax = Axis.of(Q, Q, 2.0, 20.0)
    problem = HybridCycle(fam, segs, [ax], [], None, orbit.period_s)
    u = core.newton(problem, np.concatenate([*starts, durs, [ax.mu(4.0)]]))
    down = -np.eye(len(u))[-1]
    out = {}
    for q in sorted(targets, reverse=True):
        tr = core.trace(problem, u, down, core.Settings(h_max=0.2), stop=lambda p: "past" if p.u[-1] < q else None)
        v = tr.points[-2].u.copy()
        v[-1] = ax.mu(q)
        u = core.newton(problem, v)
        out[q] = (problem.period(u), sorted(problem.multipliers(u), key=lambda z: -abs(z))[:2])
    return out


def transient(q: float) -> tuple[float, int, list[float]]:
    """(the return map's ratio (median), how many steps it is taken over, the last distinct intervals s)."""
    scene = load_scene("sequencer")
    circuit = with_value(scene.circuit, Q, q)
    sh = ShootingProblem(circuit, t_inputs_s=scene.duration_s, settings=CompiledSettings(rtol=1e-11, atol=1e-13))
    t, y = sh.run(sh.y_start, DURATION_S)
    k, xo = sh.switch_index[1], sh.x_open_mm[1]
    up = [m for m in range(1, y.shape[1]) if y[k, m - 1] < xo <= y[k, m]]
    intervals = np.diff(t[up])
    steps = np.diff(intervals)
    lo, hi = STEP_BAND
    ratios = [
        steps[i + 1] / steps[i] for i in range(len(steps) - 1) if lo < abs(steps[i]) < hi and abs(steps[i + 1]) > lo
    ]
    distinct = sorted({round(float(x), 4) for x in intervals[-16:]})
    return (float(np.median(ratios)) if ratios else float("nan")), len(ratios), distinct


def main(argv: list[str]) -> None:
    targets = [float(a) for a in argv]
    seg = segment_cycles(targets)
    print(
        "| Q_in (SLPM) | segments: period (s) | segments: multipliers | transient: return-map ratio (steps) | transient: last intervals (s) |"
    )
    print("|---:|---:|---|---|---|")
    for q in targets:
        period, mu = seg[q]
        ratio, n, distinct = transient(q)
        mus = ", ".join(f"{z.real:.5f}" + (f"{z.imag:+.5f}i" if abs(z.imag) > 1e-12 else "") for z in mu)
        rtext = f"{ratio:.5f} ({n})" if n >= 3 else "-"
        print(f"| {q:g} | {period:.8f} | {mus} | {rtext} | {', '.join(f'{x:.4f}' for x in distinct)} |")


if __name__ == "__main__":
    main(sys.argv[1:])

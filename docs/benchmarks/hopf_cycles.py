"""Cycles born at Hopf points (``analysis/continuation/hopf_cycles.py``) checked by independent
integrations with scipy (DOP853, rtol = atol = 1e-12, the lambdified field of the Hopf
equilibrium's branch combination): an unstable cycle backward in time (a repelling cycle of a
2-state system attracts in reverse time), a stable one by a long forward transient from near the
unstable equilibrium. Each compares the return time to the branch's Poincaré section, after the
transient has settled, with the continued period. The numbers of docs/continuation.md,
"Cycles born at Hopf points"; the output of

    PYTHONPATH=. python3 docs/benchmarks/hopf_cycles.py

is committed as docs/benchmarks/hopf_cycles.md.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from analog.analysis.continuation import core
from analog.analysis.continuation.equilibria import trace_equilibria
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hopf_cycles import hopf_cycle_branches, hopf_seed
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.run import single_valve_family_circuit, single_valve_parameter
from analog.circuit.parameters import with_value
from analog.model.params import ValveSystem, preset

#: (model, Q_in, damping, parameter, from, to, valve overrides, the multiplier of the point checked)
CASES = [
    ("initial", 15.0, 20.0, "damping", 10.0, 1e4, {"psi_per_mm": 10.0}, 0.98),
    ("initial", 15.0, 20.0, "qin", 17.5, 19.5, {}, 3.0),
    ("modified", 15.0, 5.0, "qin", 19.0, 22.0, {}, 3.0),
    ("modified", 15.0, 20.0, "qin", 30.0, 33.0, {}, 3.0),
]


def _returns(f, y0, normal, point, t_end, sign):
    """Return times to the section n·(y − point) = 0 of dy/dt = sign·f(y), and the crossings."""

    def event(t, y):
        return float(np.dot(normal, y - point))

    event.direction = -sign  # in forward time the cycle crosses the section along −Im q
    sol = solve_ivp(lambda t, y: sign * f(y), (0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12, events=event)
    return np.diff(sol.t_events[0]), sol.y_events[0]


def main(argv: list[str]) -> int:
    print(
        "| model | traced | Hopf point | l1 | 2π/ω (s) | checked at | multiplier | continued period (s) | scipy "
        "| relative difference | wall (s) |"
    )
    print("|---|---|---|---:|---:|---|---:|---:|---:|---:|---:|")
    for model, qin, damping, param, lo, hi, over, target in CASES:
        t0 = time.perf_counter()
        circuit = with_value(
            single_valve_family_circuit(ValveSystem(preset(model, **over), qin)), "valve__damping", damping
        )
        name, label = single_valve_parameter(param)
        family = Family(circuit, [name], 0.0, [lo])
        segments = trace_equilibria(family, Axis.of(name, label, lo, hi), core.Settings())
        for br in hopf_cycle_branches(segments, core.Settings(), [label]):
            (h,) = [s for s in br.special if s["type"] == "H"]
            seg, loc = next(
                (s, loc)
                for s in segments
                for loc in s.trace.special
                if loc.test == "H" and abs(s.problem.axis.value(loc.point.u[-1]) - h[label]) < 1e-9 * abs(h[label])
            )
            q = hopf_seed(seg.problem, loc.point.u)["q"]
            normal, y_h = q.imag / np.linalg.norm(q.imag), loc.point.u[: family.n]
            mu = [p["multipliers"][0][0] for p in br.points]
            stable = mu[0] < 1
            # the point whose multiplier is nearest the target: strong enough to settle quickly
            p = min(br.points[1:], key=lambda p: abs(math.log(p["multipliers"][0][0] / target)))
            f, _, _ = family.field_at(seg.problem.branches, [p[label]])
            y1 = np.array([p["state"][k] for k in family.state_names])
            # from 1 % of the amplitude off the cycle (outside a stable one, forward; inside an
            # unstable one, backward): it settles onto the cycle by the multiplier per period
            eq = core.newton(seg.problem, np.append(y_h, seg.problem.axis.mu(p[label])))[: family.n]
            out = (y1 - eq) / np.linalg.norm(y1 - eq)
            start, sign = (
                (y1 + 0.01 * p["amplitude"] * out, 1.0) if stable else (y1 - 0.01 * p["amplitude"] * out, -1.0)
            )
            settle = abs(math.log(1e-10 / 0.01) / math.log(p["multipliers"][0][0]))
            periods, _ = _returns(f, start, normal, y_h, (settle + 3) * p["period_s"], sign)
            diff = abs(periods[-1] - p["period_s"]) / p["period_s"]
            fixed = f"Q_in = {qin:g}" if param == "damping" else f"b = {damping:g}"
            print(
                f"| {model}, {fixed} | {label} {lo:g}..{hi:g} | {label} = {h[label]:.7g} | "
                f"{h['l1']:.4g} | {h['period_s']:.7g} | {label} = {p[label]:.10g} | {p['multipliers'][0][0]:.4g} | "
                f"{p['period_s']:.10g} | {periods[-1]:.10g} ({'forward' if stable else 'backward'}, "
                f"{len(periods)} returns) | {diff:.2g} | {time.perf_counter() - t0:.1f} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

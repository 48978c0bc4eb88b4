"""Equivalence of the back ends on scenes and on generated random circuits, pair by pair
(ngspice/scipy and compiled/scipy).

Each comparison is a row: what (scene/check window or random circuit), the pair, the metric, the
value in each of the two back ends, the difference, the named tolerance and whether it holds. Oscillations are
compared by invariants (mode, period, peaks, first opening time), steady states by their
pressures and positions interpolated at the end of the window; smooth circuits without valves by
their traces on a common grid.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np

from analog.model.params import preset
from analog.circuit.circuit import Circuit
from analog.circuit.elements import Bellows, Chamber, Custom, FlowSource, Orifice, PressureSource, Tube, Valve
from analog.circuit.elements.actuator import Actuator
from analog.circuit.elements.base import Element
from analog.circuit.elements.check_valve import CheckValve
from analog.circuit.elements.geometric import RoundOrifice, RoundTube
from analog.circuit.profiles import Profile
from analog.scenes.run import check_rows
from analog.scenes.scene import Scene


@dataclass(frozen=True)
class Tolerance:
    """A named tolerance: absolute and relative parts (|a - b| <= abs + rel * |b|) and why."""

    abs: float
    rel: float
    reason: str

    def holds(self, a: float, b: float) -> bool:
        """True when a and b agree within this tolerance (NaN == NaN)."""
        if math.isnan(a) and math.isnan(b):
            return True
        return abs(a - b) <= self.abs + self.rel * abs(b)


#: The tolerances are set by the loosest pair, ngspice (2nd-order, TMAX 1 ms) against scipy;
#: the compiled back end and scipy solve the same ODE at the same rtol and agree far tighter.
TOLERANCES = {
    "period_s": Tolerance(
        0.0,
        0.01,
        "gear-2 at TMAX 1 ms vs LSODA 1e-8 agree to ~0.1% on the single valve; "
        "1% leaves room for the ramps of the sweeps",
    ),
    "dp_max_kpa": Tolerance(
        0.5, 0.0, "a peak is sampled on each back end's own time points; 0.5 kPa is 0.7% of the 73 kPa swing"
    ),
    "dp_min_kpa": Tolerance(0.5, 0.0, "as dp_max_kpa"),
    "dp_end_kpa": Tolerance(
        0.05,
        0.0,
        "steady states (regulation, open) interpolated at the window end; "
        "both back ends resolve them to far better than 0.05 kPa",
    ),
    "x_end_mm": Tolerance(0.01, 0.0, "as dp_end_kpa, for the dome position"),
    "t_first_open_s": Tolerance(
        0.01, 0.0, "the first snap-through follows a smooth charge; 10 ms is 1% of the slowest period"
    ),
    "trace_kpa": Tolerance(
        0.01, 1e-3, "smooth circuits without valves: reltol 1e-6 / rtol 1e-8 solutions on a common grid"
    ),
    "trace_ml": Tolerance(
        0.01,
        1e-3,
        "an actuator's volume on the grid of trace_kpa: a function of its "
        "pressure, dV/dp below 1 mL/kPa in the random curves",
    ),
}
STEADY_MODES = ("regulation", "open", "closed")


def _row(what: str, metric: str, a: float, b: float, pair: tuple[str, str] = ("spice", "scipy")) -> dict:
    tol = TOLERANCES[metric]
    return {
        "what": what,
        "pair": "/".join(pair),
        "metric": metric,
        "a": a,
        "b": b,
        "diff": a - b,
        "tol_abs": tol.abs,
        "tol_rel": tol.rel,
        "ok": tol.holds(a, b),
    }


def _end_values(result, valve, t_end: float) -> tuple[float, float]:
    dp = result.pressure(valve.inlet) - result.pressure(valve.outlet)
    return float(np.interp(t_end, result.t_s, dp)), float(
        np.interp(t_end, result.t_s, result.traces[f"x({valve.name})"])
    )


def compare_scene(scene: Scene, results: dict, pair: tuple[str, str] = ("spice", "scipy")) -> list[dict]:
    """Rows comparing ``results[pair[0]]`` with ``results[pair[1]]`` on every check window."""
    rows = []
    by_window: dict[tuple, dict] = {}
    for row in check_rows(scene, {k: results[k] for k in pair}):
        by_window.setdefault((row["valve"], row["t_from_s"], row["t_to_s"]), {})[row["backend"]] = row
    for (valve_name, t_from, t_to), both in by_window.items():
        a, b = both[pair[0]], both[pair[1]]
        what = f"{scene.name} {valve_name} [{t_from:g},{t_to:g}]"
        rows.append(
            {
                "what": what,
                "pair": "/".join(pair),
                "metric": "mode",
                "a": a["mode"],
                "b": b["mode"],
                "diff": "",
                "tol_abs": "",
                "tol_rel": "",
                # two failed runs (or two windows never reached) are not an agreement
                "ok": a["mode"] == b["mode"] and a["mode"] not in ("failed", "not reached"),
                "expected": a["expected"],
                "paper_ok_a": a["ok"],
                "paper_ok_b": b["ok"],
            }
        )
        if a["mode"] != b["mode"] or "period_s" not in a:
            continue
        if a["mode"] == "oscillation":
            for metric in ("period_s", "dp_max_kpa", "dp_min_kpa"):
                rows.append(_row(what, metric, a[metric], b[metric], pair))
        else:
            valve = scene.circuit.element(valve_name)
            (dpa, xa), (dpb, xb) = (_end_values(results[k], valve, t_to) for k in pair)
            rows.append(_row(what, "dp_end_kpa", dpa, dpb, pair))
            rows.append(_row(what, "x_end_mm", xa, xb, pair))
        rows.append(_row(what, "t_first_open_s", a["t_first_open_s"], b["t_first_open_s"], pair))
    return rows


#: User-written laws for the first restriction of a random circuit with ``custom``: law, and
#: the range of its parameter k (chosen so the flows are of the order of the built-in ones').
CUSTOM_LAWS = (
    ("k * dp", (0.2, 2.0)),
    ("k * ssqrt(dp)", (1.0, 4.0)),
    ("k * sign(dp) * abs(dp)**1.5", (0.02, 0.2)),
    ("k * tanh(dp / 5) + 0.05 * max(dp, 0)", (5.0, 10.0)),
)


def physical_element(pick: random.Random):
    """A round tube, a round orifice or a check valve from n1 to n2 with parameters drawn from
    ``pick``, sized so that the flows are of the order of the built-in restrictions'."""
    kind = pick.choice(("round_tube", "round_orifice", "check_valve"))
    if kind == "round_tube":
        return RoundTube(
            "r1", "n1", "n2", pick.uniform(2.0, 4.0), pick.uniform(300.0, 2000.0), volume=pick.random() < 0.5
        )
    if kind == "round_orifice":
        return RoundOrifice("r1", "n1", "n2", pick.uniform(1.5, 3.0), cd=pick.uniform(0.6, 0.8))
    return CheckValve("r1", "n1", "n2", pick.uniform(2.0, 10.0), pick.uniform(0.2, 1.0))


def random_actuator(pick: random.Random, name: str = "c2", node: str = "n2") -> Actuator:
    """An actuator with a random measured-looking curve of ``ACTUATOR_POINTS`` points: 0 to
    ~80 kPa, 30-150 mL at rest, growing by up to 15 mL per step (C(p) ~ 0.02-0.2 SLPM s/kPa, the
    range of the random bellows)."""
    p, v = [0.0], [pick.uniform(30.0, 150.0)]
    for _ in range(ACTUATOR_POINTS - 1):
        p.append(p[-1] + pick.uniform(10.0, 30.0))
        v.append(v[-1] + pick.uniform(0.0, 15.0))
    return Actuator(name, node, tuple(zip(p, v)))


#: points of a random actuator's curve: one length, so the random actuators share compiled structures
ACTUATOR_POINTS = 5


def random_circuit(
    seed: int, with_valve: bool, custom: bool = False, physical: bool = False, actuator: bool = False
) -> tuple[Circuit, float]:
    """A random chain of a few elements (and its duration, s): a flow or pressure source into a
    chamber, a restriction (orifice or tube) to a second node with a chamber or a bellows, and a
    restriction or a valve (initial model) to the atmosphere. ``custom``: the first restriction
    is a user-defined element with a law of ``CUSTOM_LAWS`` instead (drawn from a generator of
    its own, so the rest of the circuit is that of the same seed without it); ``physical``: it
    is an element in physical units (``physical_element``, a generator of its own too);
    ``actuator``: the second node's bellows is an actuator with a measured-looking curve
    (``random_actuator``, a generator of its own)."""
    if custom + physical + actuator > 1:
        raise ValueError("random_circuit: at most one of custom, physical and actuator")
    rng = random.Random(seed)
    els: list[Element] = []
    if rng.random() < 0.75:
        q = rng.uniform(2.0, 8.0)
        prof = Profile.constant(q) if rng.random() < 0.5 else Profile(((0.0, 0.0), (rng.uniform(0.5, 3.0), q)))
        els.append(FlowSource("src", "n1", prof))
    else:
        els.append(PressureSource("src", "n1", Profile(((0.0, 0.0), (1.0, rng.uniform(20.0, 90.0))))))
    els.append(Chamber("c1", "n1", rng.uniform(0.03, 0.2)))
    first = (
        Orifice("r1", "n1", "n2", rng.uniform(0.05, 1.0))
        if rng.random() < 0.5
        else Tube("r1", "n1", "n2", rng.uniform(0.5, 5.0))
    )
    els.append(first)
    els.append(Bellows("c2", "n2", rng.uniform(0.03, 0.2), rng.choice([0.0, 0.001])))
    if with_valve:
        els.append(Valve("valve", "n2", "atm", preset("initial", damping=rng.choice([20.0, 50.0]))))
    elif rng.random() < 0.5:
        els.append(Orifice("r2", "n2", "atm", rng.uniform(0.05, 1.0)))
    else:
        els.append(Tube("r2", "n2", "atm", rng.uniform(0.5, 5.0)))
    if custom:
        pick = random.Random(f"custom-{seed}")
        law, (low, high) = pick.choice(CUSTOM_LAWS)
        els[els.index(first)] = Custom("r1", "n1", "n2", law, {"k": pick.uniform(low, high)})
    if physical:
        els[els.index(first)] = physical_element(random.Random(f"physical-{seed}"))
    if actuator:
        els[3] = random_actuator(random.Random(f"actuator-{seed}"))
    title = (
        f"random circuit {seed}"
        + (" custom" if custom else "")
        + (" physical" if physical else "")
        + (" actuator" if actuator else "")
    )
    return Circuit(tuple(els), title=title), (12.0 if with_valve else 5.0)


def _status_row(what: str, a, b, pair: tuple[str, str]) -> dict:
    """The row of a comparison that could not be made: either run failed (its status)."""
    return {
        "what": what,
        "pair": "/".join(pair),
        "metric": "status",
        "a": a.status,
        "b": b.status,
        "diff": "",
        "tol_abs": "",
        "tol_rel": "",
        "ok": False,
    }


def compare_traces(
    what: str, results: dict, duration_s: float, pair: tuple[str, str] = ("spice", "scipy")
) -> list[dict]:
    """Rows of the largest differences of two back ends (``pair``) on a common grid of 201 points
    (a smooth circuit without valves): the node pressures (``trace_kpa``) and, where the circuit
    has actuators, their volumes (``trace_ml``)."""
    a, b = results[pair[0]], results[pair[1]]
    if not (a.ok and b.ok):
        return [_status_row(what, a, b, pair)]
    grid = np.linspace(0.0, duration_s, 201)
    rows = []
    for prefix, metric in (("p(", "trace_kpa"), ("v(", "trace_ml")):
        worst = None
        for name in a.traces:
            if name.startswith(prefix) and name in b.traces:
                pa, pb = np.interp(grid, a.t_s, a.traces[name]), np.interp(grid, b.t_s, b.traces[name])
                i = int(np.argmax(np.abs(pa - pb)))
                if worst is None or abs(pa[i] - pb[i]) > abs(worst[0] - worst[1]):
                    worst = (float(pa[i]), float(pb[i]))
        if worst is not None:
            rows.append(_row(what, metric, *worst, pair))
    return rows


def gas_circuit(law: str, process: str = "isothermal") -> tuple[Circuit, float]:
    """A circuit for the compressible laws (``model/compressible``) and its duration, s: a supply
    ramped to 250 kPa and back to 0 feeds a 100 mL chamber (``process``) through a 0.8 mm round
    orifice, which vents to the atmosphere through a 0.6 mm one, both with gas law ``law``.
    Choked while the supply is high, subsonic as it falls, and the feed flows backwards while the
    supply is below the chamber; the ramps are smooth against the filling time (~1 s)."""
    supply = Profile(((0.0, 0.0), (0.5, 250.0), (2.5, 250.0), (3.0, 0.0)))
    els = (
        PressureSource("supply", "s", supply),
        RoundOrifice("feed", "s", "n", 0.8, cd=0.61, gas=law),
        Chamber("ch", "n", volume_ml=100.0, process=process),
        RoundOrifice("vent", "n", "atm", 0.6, cd=0.61, gas=law),
    )
    return Circuit(els, title=f"gas circuit {law} {process}"), 5.0


def compare_random(
    seed: int,
    with_valve: bool,
    results: dict,
    circuit: Circuit,
    duration_s: float,
    pair: tuple[str, str] = ("spice", "scipy"),
    custom: bool = False,
    physical: bool = False,
    actuator: bool = False,
) -> list[dict]:
    """Rows comparing two back ends (``pair``) on one random circuit (``custom``: made with a
    user-defined element, ``physical``: with an element in physical units, ``actuator``: with
    an actuator; ``random_circuit``). Without a valve: the worst pressure difference on a common
    grid, and the worst volume difference of the actuators' ``v(...)`` traces both runs saved."""
    what = (
        f"random-{seed}{'-valve' if with_valve else ''}{'-custom' if custom else ''}"
        f"{'-physical' if physical else ''}{'-actuator' if actuator else ''}"
    )
    a, b = results[pair[0]], results[pair[1]]
    if not (a.ok and b.ok):
        return [_status_row(what, a, b, pair)]
    if not with_valve:
        return compare_traces(what, results, duration_s, pair)
    from analog.scenes.scene import Check

    saves = tuple(circuit.default_saves())
    scene = Scene(
        what, "", "", "", circuit, duration_s, (), (Check("valve", duration_s / 2, duration_s, "-"),), saves, saves
    )
    return compare_scene(scene, results, pair)

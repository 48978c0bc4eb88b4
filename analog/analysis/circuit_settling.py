"""Where a circuit's transient from its start ends: at one of its steady states, or on a cycle.

``analyse_circuit`` runs the transient (scipy or compiled, through the one run path), searches
the steady states at the inputs of a chosen time (``circuit_equilibria``, with the transient's
end and its mean over the last half as extra guesses), and compares: each valve's mode over the
last half by the metrics of every run (``results.metrics``: oscillation when Delta p swings by
more than a kPa over two cycles or more), and the distance of the end state to the nearest
steady state.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from analog.backends.ode.assemble import assemble
from analog.backends.settings import CompiledSettings, ScipySettings
from analog.backends.simulate import simulate
from analog.circuit.circuit import Circuit
from analog.circuit.elements import Valve
from analog.model.params import ParameterError
from analog.results.metrics import OSCILLATION, compute_metrics
from analog.analysis.circuit_equilibria import LIMIT_NOTE, Combination, SteadyState, steady_states

#: The transient ends *at* a steady state when every node pressure is within this (kPa) of it
#: and every other state (dome positions, mm) within AT_MM.
AT_KPA = 1e-2
AT_MM = 1e-3


@dataclass(frozen=True)
class TransientEnd:
    """A transient of ``duration_s`` (s) in ``backend``: its status, the state at its end
    (``state_names`` order), each valve's mode over the last half (metrics), and the nearest
    steady state (index into the analysis' states, None when none was found) with the largest
    pressure (kPa) and position (mm) difference to it; ``verdict`` is ``at`` (within AT_KPA and
    AT_MM), ``oscillation`` (some valve oscillates), ``elsewhere`` or ``failed``."""

    backend: str
    duration_s: float
    status: str
    message: str
    y_end: tuple[float, ...]
    modes: tuple[str, ...]
    nearest: int | None
    distance_kpa: float
    distance_mm: float
    verdict: str


@dataclass(frozen=True)
class CircuitAnalysis:
    """The steady states of a circuit at its inputs of time ``t_inputs_s`` (s), what the search
    tried per branch combination, and the transient from the circuit's start."""

    state_names: tuple[str, ...]
    valve_names: tuple[str, ...]
    t_inputs_s: float
    states: tuple[SteadyState, ...]
    combinations: tuple[Combination, ...]
    transient: TransientEnd
    beside: tuple[TransientEnd, ...] = ()
    note: str = LIMIT_NOTE

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        tr = self.transient
        return {
            "t_inputs_s": self.t_inputs_s,
            "state_names": list(self.state_names),
            "valves": list(self.valve_names),
            "note": self.note,
            "steady_states": [s.as_dict(self.state_names, self.valve_names) for s in self.states],
            "combinations": [
                {"branches": dict(zip(self.valve_names, c.branches)), "guesses": c.n_guesses, "found": c.n_found}
                for c in self.combinations
            ],
            "transient": {
                "backend": tr.backend,
                "duration_s": tr.duration_s,
                "status": tr.status,
                "message": tr.message,
                "end": dict(zip(self.state_names, tr.y_end)),
                "modes": dict(zip(self.valve_names, tr.modes)),
                "nearest": tr.nearest,
                "distance_kpa": tr.distance_kpa,
                "distance_mm": tr.distance_mm,
                "verdict": tr.verdict,
            },
            "beside_stable": [
                {
                    "steady_state": b.nearest,
                    "verdict": b.verdict,
                    "modes": dict(zip(self.valve_names, b.modes)),
                    "distance_kpa": b.distance_kpa,
                    "distance_mm": b.distance_mm,
                }
                for b in self.beside
            ],
        }


def _distances(state_names, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Largest |a - b| over the pressures (kPa) and over the other states (mm)."""
    is_p = np.array([n.startswith("p(") for n in state_names])
    d = np.abs(a - b)
    return (float(d[is_p].max()) if is_p.any() else 0.0, float(d[~is_p].max()) if (~is_p).any() else 0.0)


def analyse_circuit(
    circuit: Circuit,
    duration_s: float,
    t_inputs_s: float | None = None,
    backend: str = "scipy",
    scipy: ScipySettings = ScipySettings(),
    compiled: CompiledSettings | None = None,
    confirm: bool = False,
) -> CircuitAnalysis:
    """Steady states of ``circuit`` with its inputs frozen at ``t_inputs_s`` (s; default the
    end of the transient, ``duration_s``), and where its transient of ``duration_s`` (s) from
    its start ends (``backend``: scipy or compiled, with those settings; compiled defaults to
    the scipy tolerances, as a scene's run does). With ``confirm``, a transient of ``duration_s``
    also starts beside each stable steady state (``BESIDE_REL``) and must end at it.

    The inputs are the circuit's own profiles: the steady states are those of the inputs at
    ``t_inputs_s``; a transient sees the inputs change as they do."""
    t_in = float(duration_s if t_inputs_s is None else t_inputs_s)
    ode = assemble(circuit)
    names = tuple(ode.state_names)
    saves = sorted(set(circuit.default_saves()) | set(names))
    if compiled is None:
        compiled = CompiledSettings(rtol=scipy.rtol, atol=scipy.atol, max_step_s=scipy.max_step_s)
    settings = {"scipy": scipy, "compiled": compiled}
    run = simulate(circuit, duration_s, backend, settings, saves=saves)
    guesses = []
    if run.ok and len(run.t_s) >= 2:
        ys = np.array([run.traces[n] for n in names])
        half = run.t_s >= 0.5 * (run.t_s[0] + run.t_s[-1])
        guesses = [ys[:, -1], ys[:, half].mean(axis=1)]  # the end; the middle of a cycle, if any
    states, combos = steady_states(ode, t_in, guesses)
    transient = _transient_end(circuit, run, names, ode.valve_names, states, backend, duration_s)
    beside = []
    if confirm:
        for i, st in enumerate(states):
            if st.stable:
                y = np.array(st.y) * (1 + BESIDE_REL) + BESIDE_REL
                r = simulate(started_at(circuit, names, y), duration_s, backend, settings, saves=saves)
                end = _transient_end(circuit, r, names, ode.valve_names, [st], backend, duration_s)
                beside.append(replace(end, nearest=i))
    return CircuitAnalysis(names, tuple(ode.valve_names), t_in, tuple(states), tuple(combos), transient, tuple(beside))


#: How far beside a stable steady state the confirming transient starts: every state moved by
#: this, relative and absolute (kPa, mm); well inside the basin of any stable state found here.
BESIDE_REL = 1e-3


def started_at(circuit: Circuit, state_names, y) -> Circuit:
    """``circuit`` starting from the state ``y`` (``state_names`` order: ``p(node)`` in kPa and
    ``x(valve)`` in mm); ParameterError for any other kind of state."""
    pressures, x0 = dict(circuit.initial_kpa), {}
    for name, value in zip(state_names, y):
        if name.startswith("p("):
            pressures[name[2:-1]] = float(value)
        elif name.startswith("x(") and isinstance(circuit.element(name[2:-1]), Valve):
            x0[name[2:-1]] = float(value)
        else:
            raise ParameterError(f"start: cannot set the state {name} of a circuit")
    elements = tuple(replace(e, x0_mm=x0[e.name]) if e.name in x0 else e for e in circuit.elements)
    return Circuit(elements, pressures, title=circuit.title)


def _transient_end(circuit, run, names, valve_names, states, backend, duration_s) -> TransientEnd:
    nan = float("nan")
    if not run.ok or len(run.t_s) < 2:
        return TransientEnd(backend, duration_s, run.status, run.message, (), (), None, nan, nan, "failed")
    y_end = np.array([run.traces[n][-1] for n in names], float)
    modes = tuple(compute_metrics(run.valve(v), circuit.element(v).valve).mode for v in valve_names)
    nearest, d_kpa, d_mm = None, nan, nan
    if states:
        dists = [_distances(names, y_end, np.array(s.y)) for s in states]
        nearest = int(np.argmin([max(d) for d in dists]))
        d_kpa, d_mm = dists[nearest]
    if OSCILLATION in modes:
        verdict = OSCILLATION
    elif nearest is not None and d_kpa <= AT_KPA and d_mm <= AT_MM:
        verdict = "at"
    else:
        verdict = "elsewhere"
    return TransientEnd(
        backend,
        duration_s,
        run.status,
        run.message,
        tuple(float(v) for v in y_end),
        modes,
        nearest,
        d_kpa,
        d_mm,
        verdict,
    )

"""The study cases: which circuit, from where, for how long, and over which window it is judged."""

from __future__ import annotations

from dataclasses import dataclass

from analog.model.params import InitialState, ValveSystem, preset
from analog.scenes.single_valve import start_state


@dataclass(frozen=True)
class Case:
    """One study case: a system, a start, a duration (s) and the judged window [t_from, t_to] (s).

    The window leaves out the start-up transient, so that errors describe the limit cycle or
    the equilibrium the user asked about.
    """

    name: str
    system: ValveSystem
    start: InitialState
    duration_s: float
    t_from_s: float
    description: str

    @property
    def t_to_s(self) -> float:
        """End of the judged window: the end of the run."""
        return self.duration_s


def oscillator(duration_s: float = 10.0) -> Case:
    """Initial model (Table 1), Q_in = 4 SLPM, b = 20 N s/mm, closed start: the relaxation
    oscillator (period ~1.197 s); judged over the second half."""
    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    return Case(
        "oscillator",
        system,
        start_state(system, "closed"),
        duration_s,
        duration_s / 2,
        "initial model, Q_in = 4 SLPM, b = 20, closed start (oscillation)",
    )


def coexistence_oscillation(duration_s: float = 5.0) -> Case:
    """Modified model (Table 2), Q_in = 15, b = 20, closed start: the oscillation mode of the
    coexistence (period ~0.495 s), with the jumps of Eq. 36 at x_open every cycle."""
    system = ValveSystem(preset("modified", damping=20.0), 15.0)
    return Case(
        "coexistence-oscillation",
        system,
        start_state(system, "closed"),
        duration_s,
        duration_s / 2,
        "modified model, Q_in = 15 SLPM, b = 20, closed start (oscillation)",
    )


def coexistence_regulation(duration_s: float = 5.0) -> Case:
    """Modified model, Q_in = 15, b = 20, started beside the stable open equilibrium: the
    regulation mode of the coexistence (dp ~28.58 kPa); judged on the final state."""
    system = ValveSystem(preset("modified", damping=20.0), 15.0)
    return Case(
        "coexistence-regulation",
        system,
        start_state(system, "equilibrium"),
        duration_s,
        duration_s / 2,
        "modified model, Q_in = 15 SLPM, b = 20, equilibrium start (regulation)",
    )


#: Inflows of the inflow-sweep case (initial model, oscillating throughout), SLPM.
SWEEP_QIN = (2.0, 4.0, 8.0, 12.0)


def inflow_sweep(duration_s: float = 10.0) -> list[Case]:
    """The initial model's oscillator over Q_in in ``SWEEP_QIN``; the study charges a sweep the
    sum of its runs' times and the worst of their errors."""
    cases = []
    for q in SWEEP_QIN:
        system = ValveSystem(preset("initial", damping=20.0), q)
        cases.append(
            Case(
                f"sweep-q{q:g}",
                system,
                start_state(system, "closed"),
                duration_s,
                duration_s / 2,
                f"initial model, Q_in = {q:g} SLPM, b = 20, closed start",
            )
        )
    return cases

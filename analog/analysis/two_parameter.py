"""Two-parameter bifurcation curves by dense bracketing (beyond the paper): the Hopf curve and
the curve of folds of limit cycles (LPC) in a plane of two parameters, for example damping b
against Q_in or against rho, over the map of which modes exist there.

Method (stated in every result): the second parameter is sampled at the given values; at each
one, the first parameter is swept over its grid and

- the Hopf points are the sign changes of tr J of the tracked equilibrium while det J > 0,
  refined by root finding (``bifurcation.hopf_points``), each with its first Lyapunov
  coefficient l1 (supercritical below zero, subcritical above);
- the LPC are where the stable cycle appears or vanishes between two grid values away from a
  Hopf point, refined by bisection to a relative width ``rel_tol`` (``bifurcation.cycle_fold``).

So each curve point is exact to ``rel_tol`` in the first parameter, and the curves are resolved
only at the sampled values of the second: a feature between two samples is missed. A
codimension-two Bautin point (generalised Hopf) is where l1 changes sign along the Hopf curve;
it is bracketed between the two samples of the second parameter where the sign differs and
reported with that bracket (no refinement: l1 near zero is itself ill-conditioned).

The grid evaluations give the mode-existence map for free: at every grid point, whether the
stable cycle exists (oscillation) and whether the tracked equilibrium is stable, and in which
mode (``model.modes``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


from analog.analysis.bifurcation import cycle_fold, hopf_points, parameter_name, stable_cycle_exists, with_parameter
from analog.analysis.equilibria import equilibria
from analog.analysis.trajectory import FlowSettings
from analog.model.params import ParameterError, ValveSystem


@dataclass(frozen=True)
class CurvePoint:
    """One point of a two-parameter curve: the second parameter's sampled value, the first
    parameter's value there, and for a Hopf point its l1 and kind."""

    value2: float
    value: float
    l1: float = math.nan
    kind: str = ""


@dataclass(frozen=True)
class TwoParameterMap:
    """The result: parameter names, the grids, per grid point (rows: second parameter, columns:
    first) whether a stable cycle exists and the modes of the stable equilibria; the
    Hopf and LPC curves; the Bautin brackets (second-parameter intervals); notes."""

    param: str
    param2: str
    values: tuple[float, ...]
    values2: tuple[float, ...]
    cycle: tuple[tuple[bool, ...], ...]
    equilibrium: tuple[tuple[str, ...], ...]  # modes of the stable equilibria ("open+regulation"), "" if none
    hopf: tuple[CurvePoint, ...]
    lpc: tuple[CurvePoint, ...]
    bautin: tuple[tuple[float, float], ...]
    rel_tol: float
    notes: tuple[str, ...] = field(default=())

    def method(self) -> str:
        """The resolution statement of this result."""
        return (
            f"dense bracketing: {len(self.values2)} values of {self.param2}, at each a sweep of "
            f"{len(self.values)} values of {self.param}; curve points exact to a relative {self.rel_tol:g} "
            f"in {self.param}, resolved only at the sampled values of {self.param2}"
        )

    def as_dict(self) -> dict:
        """Plain dict for JSON."""

        def pts(curve):
            return [
                {"value2": p.value2, "value": p.value, **({"l1": p.l1, "kind": p.kind} if p.kind else {})}
                for p in curve
            ]

        return {
            "param": self.param,
            "param2": self.param2,
            "values": list(self.values),
            "values2": list(self.values2),
            "method": self.method(),
            "stable_cycle": [list(r) for r in self.cycle],
            "stable_equilibrium": [list(r) for r in self.equilibrium],
            "hopf": pts(self.hopf),
            "lpc": pts(self.lpc),
            "bautin": [{"between": list(b)} for b in self.bautin],
            "notes": list(self.notes),
        }


def two_parameter_map(
    system: ValveSystem,
    param: str,
    values,
    param2: str,
    values2,
    settings: FlowSettings = FlowSettings(),
    rel_tol: float = 1e-4,
) -> TwoParameterMap:
    """The Hopf and LPC curves in (``param``, ``param2``) and the mode-existence map on the grid
    (see the module docstring). ``values``/``values2``: ascending grids of the two parameters
    (units of the parameters: damping N s/mm, Q_in SLPM, rho 1, ...)."""
    key, key2 = parameter_name(param), parameter_name(param2, "param2")
    if key == key2:
        raise ParameterError(f"param2: must differ from param, both are {key}")
    values = sorted(float(v) for v in values)
    values2 = sorted(float(v) for v in values2)
    if len(values) < 2 or len(values2) < 1:
        raise ParameterError("grid: need at least 2 values of param and 1 of param2")
    cycle_rows, eq_rows, hopf, lpc, notes = [], [], [], [], []
    for v2 in values2:
        s2 = with_parameter(system, key2, v2)
        exists, eq_modes = [], []
        for v in values:
            s = with_parameter(s2, key, v)
            exists.append(stable_cycle_exists(s, settings))
            # every stable steady state counts (regulation, fully open), not only the tracked one
            eq_modes.append("+".join(sorted({e.branch for e in equilibria(s) if e.stable and e.branch != "closed"})))
        cycle_rows.append(tuple(exists))
        eq_rows.append(tuple(eq_modes))
        here = hopf_points(s2, key, values)
        hopf += [CurvePoint(v2, h.value, h.l1, h.kind) for h in here]
        for (v0, e0), (v1, e1) in zip(zip(values, exists), zip(values[1:], exists[1:])):
            if e0 == e1:
                continue
            inside = [h for h in here if v0 <= h.value <= v1]
            if inside and all(h.l1 < 0 for h in inside):
                continue  # the stable cycle is born or dies in the supercritical Hopf point itself
            if inside:  # subcritical: the stable cycle need not end there; bracket it anyway
                notes.append(
                    f"{key2} = {v2:g}: a subcritical Hopf point lies between {key} = {v0:g} and "
                    f"{v1:g}, where the stable cycle appears or vanishes; the fold found there may be "
                    "where it ends"
                )
            try:
                lpc.append(CurvePoint(v2, cycle_fold(s2, key, v0, v1, settings, rel_tol)))
            except ValueError as exc:
                notes.append(f"{key2} = {v2:g}, {key} between {v0:g} and {v1:g}: {exc}")
    bautin = []
    # followed between neighbouring samples that each have one Hopf point (several: the branches
    # cannot be told apart; none: the curve leaves the grid there)
    one = {p.value2: p for p in hopf if sum(q.value2 == p.value2 for q in hopf) == 1}
    for v2a, v2b in zip(values2, values2[1:]):
        if v2a in one and v2b in one and one[v2a].l1 * one[v2b].l1 < 0:
            bautin.append((v2a, v2b))
    return TwoParameterMap(
        key,
        key2,
        tuple(values),
        tuple(values2),
        tuple(cycle_rows),
        tuple(eq_rows),
        tuple(hopf),
        tuple(lpc),
        tuple(bautin),
        rel_tol,
        tuple(notes),
    )

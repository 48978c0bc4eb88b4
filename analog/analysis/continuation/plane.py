"""The bifurcation diagram of the single valve in a plane of two parameters, traced: the curves
of Hopf points, folds of equilibria, folds of cycles and grazing cycles by continuation
(``run.continue_single_valve`` with cycles), over the map of which modes exist
(``analysis.mode_existence``, compiled batches at the resolution the user sets). The default
method of ``analyze bifurcation --param2``; the older dense bracketing stays as ``--method grid``
(``analysis.two_parameter``) for cross-checks.

Orientation as the grid method's: ``param`` is the first parameter (the one traced at the
system's value of the second), ``param2`` the second; the curves are sets of points in both.
"""

from __future__ import annotations

from dataclasses import dataclass

from analog.analysis.continuation import core
from analog.analysis.continuation.record import Branch, Continuation
from analog.analysis.mode_existence import ModeExistence
from analog.model.params import ValveSystem

#: The branch kinds that are curves in the plane, and what each is.
CURVES = {
    "hopf": "Hopf curve (H)",
    "fold": "fold of equilibria (LP)",
    "lpc": "fold of cycles (LPC)",
    "grazing": "grazing cycles (GR)",
}
#: The codimension-two points the curves report.
CODIM_TWO = ("BT", "GH", "CP")


@dataclass
class BifurcationPlane:
    """A traced two-parameter diagram: the continuation run (its equilibrium and cycle
    branches at the system's value of ``param2``, and the curves) and the mode map beneath."""

    run: Continuation
    modes: ModeExistence | None  # None when Ctrl-C stopped the curves: the map is not drawn then

    @property
    def param(self) -> str:
        return self.run.param

    @property
    def param2(self) -> str:
        return self.run.param2 or ""

    def curves(self, kind: str) -> list[Branch]:
        """The traced curves of one kind (``CURVES``), each in one piece: a curve traced both ways
        from one special point comes as two branches that start at that point; they are joined
        (the first reversed), with the special points and the status of both."""
        found = [b for b in self.run.branches if b.kind == kind]
        out, used = [], set()
        for i, a in enumerate(found):
            if i in used:
                continue
            partner = next(
                (
                    j
                    for j in range(i + 1, len(found))
                    if j not in used and found[j].points and a.points and found[j].points[0] == a.points[0]
                ),
                None,
            )
            if partner is None:
                out.append(a)
                continue
            used.add(partner)
            b = found[partner]
            status = a.status if a.status == b.status else f"{a.status} / {b.status}"
            message = a.message if a.message == b.message else "; ".join(m for m in (a.message, b.message) if m)
            out.append(
                Branch(
                    kind,
                    a.param,
                    a.param2,
                    a.branches,
                    a.points[::-1] + b.points[1:],
                    a.special + b.special,
                    status,
                    message,
                )
            )
        return out

    def codim_two(self) -> list[dict]:
        """The codimension-two points met on the curves (BT, GH, CP), once each."""
        seen, out = set(), []
        for b in self.run.branches:
            if b.kind not in CURVES:
                continue
            for s in b.special:
                key = (s["type"], round(s[self.param], 6), round(s[self.param2], 6))
                if s["type"] in CODIM_TWO and key not in seen:
                    seen.add(key)
                    out.append(s)
        return out

    def method(self) -> str:
        """How the diagram was obtained, in one sentence."""
        return (
            f"continuation: the curves traced by pseudo-arclength in ({self.param}, {self.param2}) from the "
            f"special points of the branches at {self.param2} = the system's value; "
            + (self.modes.method() if self.modes else "no mode map (interrupted)")
        )

    def as_dict(self) -> dict:
        """Plain dict for JSON: the run's JSON with the mode map and the method."""
        return {"method": self.method(), **self.run.as_dict(), "mode_map": self.modes.as_dict() if self.modes else None}


def bifurcation_plane(
    system: ValveSystem,
    param: str,
    lo: float,
    hi: float,
    param2: str,
    lo2: float,
    hi2: float,
    values,
    values2,
    settings: core.Settings = core.Settings(),
) -> BifurcationPlane:
    """The traced curves in (``param`` over [lo, hi], ``param2`` over [lo2, hi2]) of ``system``
    (parameters in their own units: damping N s/mm, Q_in SLPM, ...) and the mode map on the
    grid ``values`` x ``values2``. The system's own value of ``param2`` must lie in [lo2, hi2]
    (the curves start from the special points found there). A Ctrl-C during the curves keeps
    what was traced and skips the map (``modes`` None); one during the map raises
    KeyboardInterrupt."""
    from analog.analysis.continuation.run import continue_single_valve
    from analog.analysis.mode_existence import check_grid, mode_existence_map

    check_grid(values, values2)  # a map too large is refused before the curves, not after
    run = continue_single_valve(system, param, lo, hi, param2=param2, lo2=lo2, hi2=hi2, settings=settings, cycles=True)
    if run.status == "interrupted":
        return BifurcationPlane(run, None)
    return BifurcationPlane(run, mode_existence_map(system, run.param, values, run.param2 or param2, values2))

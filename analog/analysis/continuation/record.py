"""What a continuation run returns: branches of points with their special points, as plain
records that print as the JSON of ``analog analyze continuation``.

A branch: ``kind`` (``equilibrium``, ``cycle``, ``hopf``, ``fold``, ``grazing``), the parameter
names as the CLI spells them, its points (each a dict: the parameter values, the state by name,
``stable``, and what the kind adds), its special points (``type`` one of LP, H, BEB, LPC, PD,
NS, GR, CC, CP, BT, GH, with the parameter values and what locates them), and why it stopped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: The special points' types, with what each means (docs/continuation.md).
SPECIAL_TYPES = {
    "LP": "fold of equilibria (limit point): two equilibria meet and vanish",
    "H": "Hopf point: a pair of eigenvalues crosses the imaginary axis; l1 < 0 supercritical, > 0 subcritical",
    "BEB": "boundary equilibrium: the equilibrium reaches a valve's x_open; the branch continues on the other "
    "side or ends there",
    "LPC": "fold of cycles: two cycles meet and vanish (a Floquet multiplier at +1)",
    "PD": "period doubling (a Floquet multiplier at -1)",
    "NS": "torus (Neimark-Sacker) point: a complex pair of multipliers on the unit circle",
    "GR": "grazing: the cycle touches a valve's x_open, where its sequence of switchings changes",
    "CC": "corner collision: two valves' x_open crossings of the cycle coincide; past it they come in the "
    "other order and the branch goes on on that switching sequence",
    "CP": "cusp: two fold curves meet",
    "BT": "Bogdanov-Takens: a Hopf curve ends on a fold curve (double zero eigenvalue)",
    "GH": "generalised Hopf (Bautin): the first Lyapunov coefficient vanishes; the Hopf changes its kind",
}


@dataclass
class Branch:
    """One traced curve (see the module docstring); ``status`` is ``done`` (reached the end of
    its range), ``ended`` (at a boundary or another special point where it cannot go on),
    ``stopped`` (the numerics gave up: ``message`` says where) or ``interrupted``."""

    kind: str
    param: str
    param2: str | None = None
    branches: dict[str, str] = field(default_factory=dict)
    points: list[dict] = field(default_factory=list)
    special: list[dict] = field(default_factory=list)
    status: str = "done"
    message: str = ""

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        out = {
            "kind": self.kind,
            "param": self.param,
            "param2": self.param2,
            "valve_branches": self.branches,
            "status": self.status,
            "message": self.message,
            "points": self.points,
            "special": self.special,
        }
        return out


@dataclass
class Continuation:
    """A whole run: every branch, and what was asked (the circuit, the parameters and ranges)."""

    circuit: str
    param: str
    range: tuple[float, float]
    param2: str | None = None
    range2: tuple[float, float] | None = None
    branches: list[Branch] = field(default_factory=list)
    status: str = "done"
    message: str = ""
    wall_s: float = 0.0

    def special(self, kind: str | None = None) -> list[dict]:
        """Every special point (of one ``type`` when given), over all branches."""
        return [s for b in self.branches for s in b.special if kind is None or s["type"] == kind]

    def as_dict(self) -> dict:
        """The JSON of ``analog analyze continuation``."""
        return {
            "circuit": self.circuit,
            "param": self.param,
            "range": list(self.range),
            "param2": self.param2,
            "range2": None if self.range2 is None else list(self.range2),
            "status": self.status,
            "message": self.message,
            "wall_s": self.wall_s,
            "branches": [b.as_dict() for b in self.branches],
        }

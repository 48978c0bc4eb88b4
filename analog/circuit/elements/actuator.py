"""An actuator whose pressure-volume curve is measured: a table of (p kPa, V mL) points.

Its law is a capacitance to the atmosphere, C(p) = dn/dp, with n(p) the standard volume of the
air inside (``model/pv_curve``: isothermal ideal gas at 20 °C, n interpolated over p by a
monotone cubic, continued straight beyond the table). The cubic is written here as a sympy
``Piecewise`` on the node pressure, every knot and coefficient a circuit constant, so the ODE
back ends, the compiled code and the netlist (a ternary chain, ``render``) all evaluate the
same polynomial, and two actuators with tables of the same length share one compiled structure.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

from analog.circuit.elements.base import FILE_OR_TABLE, Element, Laws, node_field, one_node, param
from analog.model import air

# sympy is imported where the laws are built, pv_curve and pchip (numpy) where a curve is read:
# listing the element kinds (``analog elements``) loads neither
if TYPE_CHECKING:
    import sympy as sp

    from analog.model import pchip


@dataclass(frozen=True)
class Actuator(Element):
    """An actuator to the atmosphere with a measured pressure-volume curve ``curve``: a CSV
    file (header ``pressure_kpa,volume_ml``; a path relative to the scene file in a scene) or
    a table of (p kPa, V mL) points. It is kept as the checked table of points.

    Capacitance C(p) = dn/dp (SLPM s/kPa), n(p) = 60 V(p) (p_atm + p) / p_atm / 1000 SLPM s
    interpolated by pchip over the measured points; beyond the table C is its end value.
    Trace ``v(name)``: the inner volume, mL (the interpolated curve at the node's pressure).
    """

    KIND = "actuator"
    SUMMARY = "actuator with a measured pressure-volume curve (CSV of kPa, mL), monotone cubic interpolation"

    name: str
    node: str = node_field(help="node of the actuator")
    curve: tuple[tuple[float, float], ...] | str | Path = param(
        unit=FILE_OR_TABLE,
        help="CSV file with header pressure_kpa,volume_ml (relative to the scene file), or "
        "a table [[p_kpa, v_ml], ...]; pressures increasing, volumes > 0 not decreasing",
    )

    def __post_init__(self) -> None:
        from analog.model import pv_curve

        one_node(self, "an actuator must sit on a node other than atm")
        where = f"{self.name}.curve"
        if isinstance(self.curve, (str, Path)):
            points = pv_curve.read_csv(self.curve, where)
        else:
            points = pv_curve.check_points(self.curve, where)
        object.__setattr__(self, "curve", points)
        low, k = self.pieces.min_slope()
        if not low > 0:  # guaranteed by the slopes (model/pchip); checked, as it is cheap
            raise ValueError(f"{self.name}: the interpolated capacitance is {low} on interval {k + 1}")

    @cached_property
    def pieces(self) -> pchip.Pieces:
        """The monotone cubic of the stored standard volume n (SLPM s) over p (kPa)."""
        points = self.curve
        assert not isinstance(points, (str, Path))  # kept as the checked points since __post_init__
        from analog.model import pv_curve

        return pv_curve.stored_pieces(points)

    def capacitance(self, p_kpa):
        """C(p), SLPM s/kPa, as numbers (numpy): the slope of ``pieces``."""
        return self.pieces.slope(p_kpa)

    def volume_ml(self, p_kpa):
        """The interpolated inner volume at gauge pressure p, mL."""
        from analog.model import pv_curve

        return pv_curve.volume_ml(self.pieces, p_kpa)

    def _cubic(self, s, p: sp.Expr, slope: bool) -> sp.Expr:
        """The cubic of ``pieces`` (``slope``: its derivative, C(p)) as a Piecewise on p; beyond
        the knots the straight line of the end slope. Every number is a circuit constant."""
        pc, label = self.pieces, self.name
        x = [s.constant(v, f"{label}.p{k}") for k, v in enumerate(pc.x)]
        d = [s.constant(v, f"{label}.c{k}") for k, v in enumerate(pc.d)]
        if slope:
            c2 = [s.constant(2 * v, f"{label}.c2x2_{k}") for k, v in enumerate(pc.c2)]
            c3 = [s.constant(3 * v, f"{label}.c3x3_{k}") for k, v in enumerate(pc.c3)]
            inner = [d[k] + (p - x[k]) * (c2[k] + c3[k] * (p - x[k])) for k in range(len(pc.c2))]
            below, above = d[0], d[-1]
        else:
            y = [s.constant(v, f"{label}.n{k}") for k, v in enumerate(pc.y)]
            c2 = [s.constant(v, f"{label}.c2_{k}") for k, v in enumerate(pc.c2)]
            c3 = [s.constant(v, f"{label}.c3_{k}") for k, v in enumerate(pc.c3)]
            inner = [y[k] + (p - x[k]) * (d[k] + (p - x[k]) * (c2[k] + c3[k] * (p - x[k]))) for k in range(len(pc.c2))]
            below, above = y[0] + d[0] * (p - x[0]), y[-1] + d[-1] * (p - x[-1])
        pairs = [(below, p < x[0])] + [(e, p < x[k + 1]) for k, e in enumerate(inner)] + [(above, True)]
        import sympy as sp

        return sp.Piecewise(*pairs)

    def capacitance_nodes(self):
        return (self.node,)

    def laws(self, s):
        from analog.model import pv_curve

        p = s.pressure(self.node)
        stored = self._cubic(s, p, slope=False)
        volume = stored * air.P_ATM_KPA / ((air.P_ATM_KPA + p) * pv_curve.SLPM_S_PER_ML)
        return Laws(capacitances=((self.node, self._cubic(s, p, slope=True)),), traces={f"v({self.name})": volume})

    def trace_names(self):
        return (f"v({self.name})",)

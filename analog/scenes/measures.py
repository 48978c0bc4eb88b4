"""``.meas`` lines for a scene's netlist, so that ``ngspice -b`` on it prints what analog's check
rows hold (a deck without ``.meas`` or ``.print`` simulates nothing in batch mode: ngspice says
"no simulations run").

Per check window of a valve: Delta p max/min over the window and the dome position at its end
(names ``<valve>_w<i>_dp_max``, ``_dp_min``, ``_x_end``); a circuit without a valve: the max/min
of each node's pressure over the second half (``p_<node>_max``, ``_min``).
"""

from __future__ import annotations

from collections.abc import Sequence

from analog.backends.spice.render import fmt
from analog.model.checks import ATMOSPHERE


def measure_lines(scene, checks: Sequence | None = None) -> list[str]:
    """``.meas`` lines (with a comment per window) of ``checks`` (None: the scene's own)."""
    lines = []
    for i, check in enumerate(scene.checks if checks is None else checks, start=1):
        v = scene.circuit.element(check.valve)
        # ngspice's .meas finds saved vectors only: a difference of two nodes goes through par()
        probe = f"v({v.inlet})" if v.outlet == ATMOSPHERE else f"par('v({v.inlet})-v({v.outlet})')"
        span = f"from={fmt(check.t_from_s)} to={fmt(check.t_to_s)}"
        tag = f"{v.name}_w{i}"
        lines += [
            f"* window {i}: {fmt(check.t_from_s)}-{fmt(check.t_to_s)} s, the paper reports {check.mode}",
            f".meas tran {tag}_dp_max MAX {probe} {span}",
            f".meas tran {tag}_dp_min MIN {probe} {span}",
            f".meas tran {tag}_x_end FIND v(x{v.name}.dome) AT={fmt(check.t_to_s)}",
        ]
    return lines


def node_measure_lines(scene) -> list[str]:
    """``.meas`` lines of each saved node pressure, max and min over the second half."""
    span = f"from={fmt(scene.duration_s / 2)} to={fmt(scene.duration_s)}"
    lines = []
    for name in scene.saves:
        if name.startswith("p(") and name[2:-1] != ATMOSPHERE:
            node = name[2:-1]
            lines += [f".meas tran p_{node}_max MAX v({node}) {span}", f".meas tran p_{node}_min MIN v({node}) {span}"]
    return lines

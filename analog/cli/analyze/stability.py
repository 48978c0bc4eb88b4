"""``analog analyze stability``: the minimum damping of Eq. 35 and the stable regulation inflows
(Fig. 7); with a CIRCUIT the steady states of any circuit and their eigenvalues."""

from __future__ import annotations

import math

from analog.cli.analyze.common import analysis_system, emit
from analog.cli.circuit_analysis import add_circuit_analysis


def register(what) -> None:
    """Add ``stability`` to the ``analog analyze`` sub-parsers."""
    add_circuit_analysis(
        what,
        "stability",
        "minimum damping of Eq. 35 and the stable regulation inflows (Fig. 7) "
        "(or, with CIRCUIT, the steady states of a circuit and their eigenvalues)",
        cmd_stability,
    )


def cmd_stability(args) -> int:
    """``analyze stability``: b_min of Eq. 35 (N s/mm) and the stable regulation inflows (SLPM), or a CIRCUIT's."""
    from analog.cli.circuit_analysis import cmd_circuit, refuse_circuit_flags

    if args.circuit:
        return cmd_circuit(args, True, emit)
    refuse_circuit_flags(args)
    from analog.analysis.stability import regulation_damping, stable_inflow_ranges

    system = analysis_system(args)
    rep = regulation_damping(system)
    ranges = stable_inflow_ranges(system)
    payload = rep.as_dict()
    payload.update(
        {
            "q_in_slpm": system.q_in_slpm,
            "psi_per_mm": system.valve.psi_per_mm,
            "stable_inflow_ranges": [r.__dict__ for r in ranges],
        }
    )
    b = "inf (det J < 0: a saddle for every b)" if math.isinf(rep.b_min) else f"{rep.b_min:.1f} N s/mm"
    e = rep.equilibrium
    lines = [
        f"regulation equilibrium at Q_in = {system.q_in_slpm:g} SLPM: x = {e.x_mm:.4f} mm, "
        f"dp = {e.dp_kpa:.3f} kPa, {e.kind} at b = {system.valve.damping:g}",
        f"minimum damping (Eq. 35): b_min = {b}",
        "stable regulation inflows at this b: "
        + (", ".join(f"{r.q_lo_slpm:.3f}..{r.q_hi_slpm:.3f} SLPM" for r in ranges) or "none"),
    ]

    def fig():
        from analog.studies.stability_plot import stability_region_figure

        fig = stability_region_figure(
            system.valve, [system.valve.psi_per_mm], system.c0, point=(system.valve.damping, system.q_in_slpm)
        )
        fig.suptitle(
            f"{args.model} model: where the regulation equilibrium is stable\n(star: b = "
            f"{system.valve.damping:g} N s/mm, Q_in = {system.q_in_slpm:g} SLPM)"
        )
        return fig

    return emit(args, payload, "\n".join(lines), fig, "stability")

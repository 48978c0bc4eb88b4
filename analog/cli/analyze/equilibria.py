"""``analog analyze equilibria``: the equilibria for Q_in, their Jacobian and kind, and the folds
of the equilibrium curve; with a CIRCUIT the steady states of any circuit (``circuit_analysis.py``)."""

from __future__ import annotations

from analog.cli.analyze.common import analysis_system, emit
from analog.cli.circuit_analysis import add_circuit_analysis


def register(what) -> None:
    """Add ``equilibria`` to the ``analog analyze`` sub-parsers."""
    add_circuit_analysis(
        what,
        "equilibria",
        "equilibria for Q_in, their Jacobian and kind; folds of the curve "
        "(or, with CIRCUIT, the steady states of any circuit or scene)",
        cmd_equilibria,
    )


def _eq_row(e) -> dict:
    return {
        "x_mm": e.x_mm,
        "dp_kpa": e.dp_kpa,
        "q_out_slpm": e.q_out_slpm,
        "kind": e.kind,
        "stable": e.stable,
        "branch": e.branch,
        "det": e.det,
        "trace": e.trace,
        "eigenvalues": [[ev.real, ev.imag] for ev in e.eigenvalues],
    }


def cmd_equilibria(args) -> int:
    """``analyze equilibria``: the equilibria (x mm, dp kPa) and folds (SLPM), or a CIRCUIT's steady states."""
    from analog.cli.circuit_analysis import cmd_circuit, refuse_circuit_flags

    if args.circuit:
        return cmd_circuit(args, False, emit)
    refuse_circuit_flags(args)
    from analog.analysis.equilibria import equilibria
    from analog.analysis.nullclines import folds
    from analog.model.modes import mode_bounds

    system = analysis_system(args)
    eqs = equilibria(system)
    fo = folds(system.valve)
    bounds = mode_bounds(system.valve)
    payload = {
        "q_in_slpm": system.q_in_slpm,
        "equilibria": [_eq_row(e) for e in eqs],
        "folds": fo.as_dict(),
        "mode_bounds": bounds.as_dict(),
    }
    count = f"{len(eqs)} {'equilibrium' if len(eqs) == 1 else 'equilibria'}"
    lines = [f"Q_in = {system.q_in_slpm:g} SLPM, b = {system.valve.damping:g} N s/mm: {count}"]
    for e in eqs:
        lines.append(
            f"  x = {e.x_mm:8.4f} mm  dp = {e.dp_kpa:8.3f} kPa  {e.kind:16s} ({e.branch})  "
            f"det = {e.det:.4g}  tr = {e.trace:.4g}"
        )
    if fo.coexistence:
        at_jump = " (at the jump of c_v at x_open: Q_eq falls from there)" if fo.plus_at_jump else ""
        lines.append(f"folds: Q+_fold = {fo.q_plus_slpm:.3f} SLPM{at_jump}, Q-_fold = {fo.q_minus_slpm:.3f} SLPM")
    else:
        lines.append("folds: none (Q_eq(x) is monotone: regulation and fully open cannot coexist)")
    lines.append(f"Q-_reg (Eq. 38) = {fo.q_reg_minus_slpm:.4g} SLPM")
    if bounds.by_folds:
        lines.append(
            f"stretches by x: closed <= {bounds.x_open_mm:.4f} < regulation <= {bounds.saddle_start_mm:.4f} "
            f"< saddle < {bounds.saddle_end_mm:.4f} <= regulation < {bounds.open_start_mm:.4f} <= open "
            "(mm; open from the pressure minimum, Sec. 4.1)"
        )
    else:
        lines.append(
            f"stretches by x: closed <= {bounds.x_open_mm:.4f} < regulation < {bounds.open_start_mm:.4f} "
            "<= open (mm; no folds; open from the pressure minimum, Sec. 4.1)"
        )
    lines.append("mode of each equilibrium: its stretch if stable; saddle or unstable where an eigenvalue grows")

    def fig():
        from analog.studies.phase_plane_plot import nullcline_figure

        return nullcline_figure(system, f"{args.model} model: nullclines at Q_in = {system.q_in_slpm:g} SLPM")

    return emit(args, payload, "\n".join(lines), fig, "equilibria")

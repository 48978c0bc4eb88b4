"""``analog analyze inflow``: period, partial cycle times and pressures against Q_in, and where
oscillation ends; with ``--confirm`` checked by transients."""

from __future__ import annotations

from analog.backends import registry
from analog.cli.analyze.common import (
    add_analysis_args,
    analysis_system,
    confirm_header,
    emit,
    flow_settings,
    fmt,
    inflows,
    worst,
)
from analog.cli.common import number


def register(what) -> None:
    """Add ``inflow`` to the ``analog analyze`` sub-parsers."""
    p = what.add_parser("inflow", help="period, partial cycle times and pressures against Q_in; where oscillation ends")
    add_analysis_args(p)
    p.add_argument("--qmin", type=number, default=1.0, help="lowest inflow, SLPM (default 1)")
    p.add_argument("--qmax", type=number, default=35.0, help="highest inflow, SLPM (default 35)")
    p.add_argument("--n", type=int, default=35, help="number of inflows (default 35)")
    p.add_argument(
        "--no-refine",
        action="store_true",
        help="the grid only: no refinement of the fastest oscillation or of the end of oscillation",
    )
    p.add_argument("--confirm", action="store_true", help="check each row by transients (see --confirm-backend)")
    p.add_argument(
        "--confirm-backend",
        choices=registry.names(),
        default="compiled",
        help="back end of the confirming transients (default compiled)",
    )
    p.set_defaults(func=cmd_inflow)


def cmd_inflow(args) -> int:
    """``analyze inflow``: period (s), partial times (s) and pressures (kPa) per Q_in (SLPM); the end of oscillation."""
    from analog.analysis.inflow import inflow_curves

    system = analysis_system(args)
    res = inflow_curves(system, inflows(args), flow_settings(args), not args.no_refine)
    payload = res.as_dict()
    fo, end = res.folds, res.end
    lines = [
        f"{args.model} model, b = {system.valve.damping:g} N s/mm, against Q_in:",
        "   Q_in    period     f  T_open T_closed  cycle dp [kPa]   dp_reg [kPa]   dp_open [kPa]",
        "  SLPM       [s]  [Hz]     [s]      [s]",
    ]
    for r in res.rows:
        reg = (
            "-" if r.dp_regulation_kpa is None else f"{r.dp_regulation_kpa:7.3f} {'S' if r.regulation_stable else 'U'}"
        )
        opn = "-" if r.dp_open_kpa is None else f"{r.dp_open_kpa:7.3f} {'S' if r.open_stable else 'U'}"
        cyc = "-" if not r.oscillation else f"{r.cycle_dp_min_kpa:.2f}..{r.cycle_dp_max_kpa:.2f}"
        lines.append(
            f"  {r.q_in_slpm:6.2f} {fmt(r.period_s, '8.4f'):>9} "
            f"{fmt(1 / r.period_s if r.oscillation and r.period_s is not None else None, '5.2f'):>5} "
            f"{fmt(r.t_open_s, '7.4f'):>7} {fmt(r.t_closed_s, '8.4f'):>8}  {cyc:>14}  {reg:>13}  {opn:>14}"
        )
    if res.q_fastest_slpm is not None and res.period_fastest_s is not None:  # (found together)
        lines.append(
            f"fastest oscillation: period {res.period_fastest_s:.5f} s ({1 / res.period_fastest_s:.4f} Hz) "
            f"at Q_in = {res.q_fastest_slpm:.3f} SLPM"
        )
    if fo.coexistence:
        lines.append(
            f"folds of Eq. 19: Q+_fold = {fo.q_plus_slpm:.4f} SLPM (regulation ends), "
            f"Q-_fold = {fo.q_minus_slpm:.4f} SLPM (fully open begins)"
        )
    lines.append(
        "regulation stable at this b for Q_in in "
        + (", ".join(f"{a:.4f}..{b:.4f}" for a, b in res.regulation_stable_slpm) or "none")
        + " SLPM"
    )
    if end is not None:
        past = "" if end.q_minus_slpm is None else f", {end.q_end_slpm - end.q_minus_slpm:+.6f} SLPM from Q-_fold"
        lines.append(
            f"oscillation ends at Q_in = {end.q_end_slpm:.6f} SLPM (+-{end.resolution_slpm:.1e}){past}; "
            f"period at Q-_fold {fmt(end.period_at_q_minus_s, '.4f')} s"
        )
        lines.append(
            "  approach: "
            + ", ".join(
                f"T({d:.0e} below) = {fmt(t, '.4f')} s" for d, t in zip(end.approach_slpm, end.approach_period_s)
            )
        )
        lines.append(
            f"  dT/d ln(1/distance) = {fmt(end.log_slope_s, '.4f')} s; 1/lambda_u of the saddle there = "
            f"{fmt(None if not end.saddle_lambda_u else 1 / end.saddle_lambda_u, '.4f')} s"
        )
    if args.confirm:
        payload["transients"], more = _confirm_inflow(args, system, res.rows)
        lines += more

    def fig():
        from analog.studies.inflow_plot import inflow_figure

        return inflow_figure(
            res, f"{args.model} model, b = {system.valve.damping:g} N s/mm: modes against Q_in", system.valve
        )

    return emit(args, payload, "\n".join(lines), fig, "inflow")


def _confirm_inflow(args, system, rows) -> tuple[list[dict], list[str]]:
    """Transients beside the analysis: from the closed start (mode, period, partial times)
    and from beside a stable regulation equilibrium (its pressure), one pair per row."""
    from analog.backends.simulate import simulate_valve
    from analog.model.params import InitialState, ValveSystem
    from analog.results.metrics import compute_metrics

    checks = []
    for r in rows:
        s = ValveSystem(system.valve, r.q_in_slpm, system.c0)
        run = simulate_valve(s, InitialState.closed(s.valve), args.duration, args.confirm_backend)
        m = compute_metrics(run, s.valve)
        c = {
            "q_in_slpm": r.q_in_slpm,
            "mode": m.mode,
            "period_s": m.period_s,
            "t_open_s": m.t_open_s,
            "t_closed_s": m.t_closed_s,
            "agrees": (m.mode == "oscillation") == r.oscillation,
        }
        if r.oscillation and m.mode == "oscillation":
            c["period_rel_diff"] = abs(m.period_s / r.period_s - 1)
        if r.regulation_stable:
            run = simulate_valve(
                s, InitialState(r.dp_regulation_kpa * 1.001, _regulation_x(s)), args.duration, args.confirm_backend
            )
            mr = compute_metrics(run, s.valve)
            c.update(
                {"regulation_start": mr.mode, "dp_regulation_abs_diff_kpa": abs(mr.dp_final_kpa - r.dp_regulation_kpa)}
            )
            c["agrees"] = c["agrees"] and mr.mode == "regulation"
        checks.append(c)
    lines = [
        f"  {confirm_header(args, checks, 'inflows')}; period within {worst(checks, 'period_rel_diff')} relative, "
        f"regulation dp within {worst(checks, 'dp_regulation_abs_diff_kpa')} kPa"
    ]
    lines += [f"    disagreement at Q_in = {c['q_in_slpm']:g}: {c}" for c in checks if not c["agrees"]]
    return checks, lines


def _regulation_x(system) -> float:
    from analog.analysis.equilibria import equilibria
    from analog.model.modes import REGULATION

    return next(e.x_mm for e in equilibria(system) if e.branch == REGULATION)

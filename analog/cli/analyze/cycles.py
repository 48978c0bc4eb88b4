"""``analog analyze cycles``: the stable and unstable limit cycles of the valve (Poincare section),
with ``--confirm`` checked by transients of both back ends."""

from __future__ import annotations

from analog.cli.analyze.common import add_analysis_args, analysis_system, emit, flow_settings


def register(what) -> None:
    """Add ``cycles`` to the ``analog analyze`` sub-parsers."""
    p = what.add_parser("cycles", help="stable and unstable limit cycles (Poincare section)")
    add_analysis_args(p)
    p.add_argument(
        "--scan",
        type=int,
        default=0,
        metavar="N",
        help="scan the section at N points for every cycle (default: iterate for the principal ones)",
    )
    p.add_argument("--confirm", action="store_true", help="also run both back ends from the closed start")
    p.set_defaults(func=cmd_cycles)


def cmd_cycles(args) -> int:
    """``analyze cycles``: the limit cycles (period s, dp kPa, multiplier), with ``--confirm`` beside transients."""
    from analog.analysis.cycles import limit_cycles, principal_cycles

    system = analysis_system(args)
    settings = flow_settings(args)
    cycles = limit_cycles(system, args.scan, settings) if args.scan else principal_cycles(system, settings)
    payload = {"q_in_slpm": system.q_in_slpm, "damping": system.valve.damping, "cycles": [c.as_dict() for c in cycles]}
    lines = [f"limit cycles at Q_in = {system.q_in_slpm:g} SLPM, b = {system.valve.damping:g} N s/mm:"]
    for c in cycles:
        lines.append(
            f"  {'stable  ' if c.stable else 'unstable'}  period = {c.period_s:.5f} s  "
            f"dp = {c.dp_min_kpa:.3f}..{c.dp_max_kpa:.3f} kPa  multiplier = {c.multiplier:.3g}"
            + ("  (slides along x_open)" if c.sliding else "")
        )
    if not cycles:
        lines.append("  none")
    if args.confirm:
        from analog.results.metrics import compute_metrics
        from analog.model.params import InitialState
        from analog.backends.registry import group
        from analog.backends.simulate import simulate_valve

        stable = [c for c in cycles if c.stable]
        checks = []
        for backend in group("both"):
            r = simulate_valve(system, InitialState.closed(system.valve), args.duration, backend)
            m = compute_metrics(r, system.valve)
            checks.append(
                {
                    "backend": backend,
                    "mode": m.mode,
                    "period_s": m.period_s,
                    "dp_max_kpa": m.dp_max_kpa,
                    "dp_min_kpa": m.dp_min_kpa,
                }
            )
            if stable:
                c = stable[-1]
                lines.append(
                    f"  {backend:5s} transient from closed: {m.mode}, period {m.period_s:.5f} s "
                    f"(cycle {c.period_s:.5f}), dp {m.dp_min_kpa:.3f}..{m.dp_max_kpa:.3f} kPa"
                )
            else:
                lines.append(f"  {backend:5s} transient from closed: {m.mode}")
        payload["transients"] = checks

    def fig():
        from analog.studies.phase_plane_plot import cycles_figure

        return cycles_figure(
            system,
            cycles,
            f"{args.model} model, Q_in = {system.q_in_slpm:g} SLPM, b = {system.valve.damping:g} N s/mm: limit cycles",
        )

    return emit(args, payload, "\n".join(lines), fig, "cycles")

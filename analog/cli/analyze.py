"""``analog analyze`` and ``analog figures``: phase-plane analysis from the command line.

``analog analyze equilibria|stability|cycles|bifurcation|modes|inflow|sensitivity|fit`` take the model flags of
``analog simulate`` (plus ``--psi``), print a table or, with ``--json``, one JSON object, and
with ``--out DIR`` also write that JSON and a figure into DIR. ``equilibria`` and ``stability``
also take a CIRCUIT (scene, .toml or .cir): its steady states (``circuit_analysis.py``). ``analog figures --out DIR``
regenerates the model figures of the paper.
"""

from __future__ import annotations

import argparse
import sys
import math
from pathlib import Path

from analog.cli.circuit_analysis import add_circuit_args
from analog.cli.common import number as _number, system_from as _system
from analog.model.params import ParameterError


def _dumps(payload: dict) -> str:
    from analog.results.files import to_json
    return to_json(payload)


def _analysis_system(args):
    """The ValveSystem of the model flags; ``--duration`` and ``--confirm-backend`` without
    ``--confirm`` are refused (only its transients use them), not silently ignored. The solver
    and start flags are not on the analyses' parsers at all (they integrate with
    ``--cycle-rtol`` from their own starts)."""
    from analog.cli.common import refuse
    unused = set() if getattr(args, "confirm", False) else {"duration", "confirm_backend"}
    refuse(getattr(args, "given", set()) & unused, "without --confirm (they set its transients)")
    system = _system(args)
    if args.psi is not None:
        from analog.model.params import ValveSystem
        system = ValveSystem(system.valve.with_overrides(psi_per_mm=args.psi), system.q_in_slpm, system.c0)
    return system


def _emit(args, payload: dict, text: str, figure=None, name: str = "analysis") -> int:
    """Print JSON or text; with --out write <name>.json and, if given, <name>.png."""
    if args.out:
        from analog.results.files import write_atomic
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / f"{name}.json", _dumps(payload) + "\n")
        if figure is not None:
            from analog.studies.figures import to_png
            write_atomic(out / f"{name}.png", to_png(figure()))
    print(_dumps(payload) if args.json else text)
    return 0


def _eq_row(e) -> dict:
    return {"x_mm": e.x_mm, "dp_kpa": e.dp_kpa, "q_out_slpm": e.q_out_slpm, "kind": e.kind,
            "stable": e.stable, "branch": e.branch, "det": e.det, "trace": e.trace,
            "eigenvalues": [[ev.real, ev.imag] for ev in e.eigenvalues]}


def cmd_equilibria(args) -> int:
    from analog.cli.circuit_analysis import cmd_circuit, refuse_circuit_flags
    if args.circuit:
        return cmd_circuit(args, False, _emit)
    refuse_circuit_flags(args)
    from analog.analysis.equilibria import equilibria
    from analog.analysis.nullclines import folds
    from analog.model.modes import mode_bounds
    system = _analysis_system(args)
    eqs = equilibria(system)
    fo = folds(system.valve)
    bounds = mode_bounds(system.valve)
    payload = {"q_in_slpm": system.q_in_slpm, "equilibria": [_eq_row(e) for e in eqs], "folds": fo.as_dict(),
               "mode_bounds": bounds.as_dict()}
    lines = [f"Q_in = {system.q_in_slpm:g} SLPM, b = {system.valve.damping:g} N s/mm: {len(eqs)} equilibria"]
    for e in eqs:
        lines.append(f"  x = {e.x_mm:8.4f} mm  dp = {e.dp_kpa:8.3f} kPa  {e.kind:16s} ({e.branch})  "
                     f"det = {e.det:.4g}  tr = {e.trace:.4g}")
    if fo.coexistence:
        at_jump = " (at the jump of c_v at x_open: Q_eq falls from there)" if fo.plus_at_jump else ""
        lines.append(f"folds: Q+_fold = {fo.q_plus_slpm:.3f} SLPM{at_jump}, Q-_fold = {fo.q_minus_slpm:.3f} SLPM")
    else:
        lines.append("folds: none (Q_eq(x) is monotone: regulation and fully open cannot coexist)")
    lines.append(f"Q-_reg (Eq. 38) = {fo.q_reg_minus_slpm:.4g} SLPM")
    if bounds.by_folds:
        lines.append(f"stretches by x: closed <= {bounds.x_open_mm:.4f} < regulation <= {bounds.saddle_start_mm:.4f} "
                     f"< saddle < {bounds.saddle_end_mm:.4f} <= regulation < {bounds.open_start_mm:.4f} <= open "
                     "(mm; open from the pressure minimum, Sec. 4.1)")
    else:
        lines.append(f"stretches by x: closed <= {bounds.x_open_mm:.4f} < regulation < {bounds.open_start_mm:.4f} "
                     "<= open (mm; no folds; open from the pressure minimum, Sec. 4.1)")
    lines.append("mode of each equilibrium: its stretch if stable; saddle or unstable where an eigenvalue grows")

    def fig():
        from analog.studies.figures import nullcline_figure
        return nullcline_figure(system, f"{args.model} model: nullclines at Q_in = {system.q_in_slpm:g} SLPM")
    return _emit(args, payload, "\n".join(lines), fig, "equilibria")


def cmd_stability(args) -> int:
    from analog.cli.circuit_analysis import cmd_circuit, refuse_circuit_flags
    if args.circuit:
        return cmd_circuit(args, True, _emit)
    refuse_circuit_flags(args)
    from analog.analysis.stability import regulation_damping, stable_inflow_ranges
    system = _analysis_system(args)
    rep = regulation_damping(system)
    ranges = stable_inflow_ranges(system)
    payload = rep.as_dict()
    payload.update({"q_in_slpm": system.q_in_slpm, "psi_per_mm": system.valve.psi_per_mm,
                    "stable_inflow_ranges": [r.__dict__ for r in ranges]})
    b = "inf (det J < 0: a saddle for every b)" if math.isinf(rep.b_min) else f"{rep.b_min:.1f} N s/mm"
    e = rep.equilibrium
    lines = [f"regulation equilibrium at Q_in = {system.q_in_slpm:g} SLPM: x = {e.x_mm:.4f} mm, "
             f"dp = {e.dp_kpa:.3f} kPa, {e.kind} at b = {system.valve.damping:g}",
             f"minimum damping (Eq. 35): b_min = {b}",
             "stable regulation inflows at this b: " + (", ".join(
                 f"{r.q_lo_slpm:.3f}..{r.q_hi_slpm:.3f} SLPM" for r in ranges) or "none")]

    def fig():
        from analog.studies.figures import stability_region_figure
        fig = stability_region_figure(system.valve, [system.valve.psi_per_mm], system.c0,
                                      point=(system.valve.damping, system.q_in_slpm))
        fig.suptitle(f"{args.model} model: where the regulation equilibrium is stable\n(star: b = "
                     f"{system.valve.damping:g} N s/mm, Q_in = {system.q_in_slpm:g} SLPM)")
        return fig
    return _emit(args, payload, "\n".join(lines), fig, "stability")


def _flow_settings(args):
    from analog.analysis.trajectory import FlowSettings
    return FlowSettings(rtol=args.cycle_rtol, atol=args.cycle_rtol)


def cmd_cycles(args) -> int:
    from analog.analysis.cycles import limit_cycles, principal_cycles
    system = _analysis_system(args)
    settings = _flow_settings(args)
    cycles = limit_cycles(system, args.scan, settings) if args.scan else principal_cycles(system, settings)
    payload = {"q_in_slpm": system.q_in_slpm, "damping": system.valve.damping,
               "cycles": [c.as_dict() for c in cycles]}
    lines = [f"limit cycles at Q_in = {system.q_in_slpm:g} SLPM, b = {system.valve.damping:g} N s/mm:"]
    for c in cycles:
        lines.append(f"  {'stable  ' if c.stable else 'unstable'}  period = {c.period_s:.5f} s  "
                     f"dp = {c.dp_min_kpa:.3f}..{c.dp_max_kpa:.3f} kPa  multiplier = {c.multiplier:.3g}"
                     + ("  (slides along x_open)" if c.sliding else ""))
    if not cycles:
        lines.append("  none")
    if args.confirm:
        from analog.results.metrics import compute_metrics
        from analog.model.params import InitialState
        from analog.backends.simulate import simulate_valve
        stable = [c for c in cycles if c.stable]
        checks = []
        for backend in ("spice", "scipy"):
            r = simulate_valve(system, InitialState.closed(system.valve), args.duration, backend)
            m = compute_metrics(r, system.valve)
            checks.append({"backend": backend, "mode": m.mode, "period_s": m.period_s,
                           "dp_max_kpa": m.dp_max_kpa, "dp_min_kpa": m.dp_min_kpa})
            if stable:
                c = stable[-1]
                lines.append(f"  {backend:5s} transient from closed: {m.mode}, period {m.period_s:.5f} s "
                             f"(cycle {c.period_s:.5f}), dp {m.dp_min_kpa:.3f}..{m.dp_max_kpa:.3f} kPa")
            else:
                lines.append(f"  {backend:5s} transient from closed: {m.mode}")
        payload["transients"] = checks

    def fig():
        from analog.studies.figures import cycles_figure
        return cycles_figure(system, cycles, f"{args.model} model, Q_in = {system.q_in_slpm:g} SLPM, "
                                             f"b = {system.valve.damping:g} N s/mm: limit cycles")
    return _emit(args, payload, "\n".join(lines), fig, "cycles")


def _grid(system, param: str, values_text, start, stop, n: int, flags: tuple[str, str, str, str]) -> list[float]:
    """A parameter's grid: comma-separated ``values_text``, or ``start``..``stop`` in ``n``
    values (log-spaced for damping), or the parameter's default grid. ``flags``: the names of
    the four flags (values, from, to, n) for the messages."""
    import numpy as np
    from analog.analysis.bifurcation import default_values, parameter_name
    f_values, f_from, f_to, f_n = flags
    if values_text:
        try:
            return [float(v) for v in values_text.split(",")]
        except ValueError:
            raise ParameterError(f"{f_values}: expected comma-separated numbers, got {values_text!r}") from None
    if n < 1:
        raise ParameterError(f"{f_n}: the number of values must be >= 1, got {n}")
    if start is not None or stop is not None:
        if start is None or stop is None:
            raise ParameterError(f"{f_from}/{f_to}: give both --{f_from} and --{f_to}")
        if not stop > start:
            raise ParameterError(f"{f_from}/{f_to}: --{f_to} must be above --{f_from}, got {start:g} and {stop:g}")
        if parameter_name(param) == "damping" and start > 0:
            return list(np.geomspace(start, stop, n))
        return list(np.linspace(start, stop, n))
    return list(default_values(param, system, n))


def _values(args, system) -> list[float]:
    """The grid of ``--param``."""
    return _grid(system, args.param, args.values, args.start_value, args.stop_value, args.n,
                 ("values", "from", "to", "n"))


def _values2(args, system) -> list[float]:
    """The grid of ``--param2``: ``--values2``, or ``--from2/--to2/--n2`` (log-spaced for damping)."""
    return _grid(system, args.param2, args.values2, args.from2, args.to2, args.n2, ("values2", "from2", "to2", "n2"))


def cmd_two_parameter(args) -> int:
    """``analyze bifurcation --param2``: Hopf and LPC curves in two parameters, mode-existence map."""
    from analog.analysis.bifurcation import parameter_name
    from analog.analysis.two_parameter import two_parameter_map
    system = _analysis_system(args)
    parameter_name(args.param2, "param2")   # a wrong name is refused as --param2's, before any grid
    if args.confirm or args.no_cycles:
        raise ParameterError("param2: --confirm and --no-cycles apply to a one-parameter sweep")
    res = two_parameter_map(system, args.param, _values(args, system), args.param2, _values2(args, system),
                            _flow_settings(args))
    payload = res.as_dict()
    lines = [f"{res.param} x {res.param2} at {_fixed_text(system, res)} ({res.method()})"]
    for name, curve in (("hopf", res.hopf), ("lpc (fold of limit cycles)", res.lpc)):
        lines.append(f"{name}: " + ("none" if not curve else ""))
        for p in curve:
            extra = f"  ({p.kind}, l1 = {p.l1:.3g})" if p.kind else ""
            lines.append(f"  {res.param2} = {p.value2:<10.6g} {res.param} = {p.value:.6g}{extra}")
    lines.append("bautin (l1 changes sign on the Hopf curve): "
                 + (", ".join(f"{res.param2} between {a:g} and {b:g}" for a, b in res.bautin) or "none found"))
    lines += [f"note: {n}" for n in res.notes]

    def fig():
        from analog.studies.two_parameter_plot import two_parameter_figure
        return two_parameter_figure(res, f"{args.model} model, {_fixed_text(system, res)}: Hopf and LPC curves "
                                         f"over the modes that exist\n({res.method()})")
    return _emit(args, payload, "\n".join(lines), fig, "bifurcation2")


def _fixed_text(system, res) -> str:
    fixed = []
    if "q_in_slpm" not in (res.param, res.param2):
        fixed.append(f"Q_in = {system.q_in_slpm:g} SLPM")
    if "damping" not in (res.param, res.param2):
        fixed.append(f"b = {system.valve.damping:g} N s/mm")
    return ", ".join(fixed) or "the model's other values"


def cmd_bifurcation(args) -> int:
    from analog.analysis.bifurcation import bifurcations
    if args.param2 is not None:
        return cmd_two_parameter(args)
    if args.values2 or args.from2 is not None or args.to2 is not None or "n2" in getattr(args, "given", set()):
        raise ParameterError("param2: --values2, --from2, --to2 and --n2 need --param2")
    system = _analysis_system(args)
    values = _values(args, system)
    res = bifurcations(system, args.param, values, _flow_settings(args), with_cycles=not args.no_cycles)
    payload = res.as_dict()
    lines = [f"{res.param} sweep over {len(values)} values at Q_in = {system.q_in_slpm:g} SLPM"]
    for r in res.rows:
        e = r.equilibrium
        eq = "no equilibrium" if e is None else f"{e.kind:16s} x = {e.x_mm:.4f} mm"
        cyc = ", ".join(f"{'S' if c.stable else 'U'} {c.dp_min_kpa:.2f}..{c.dp_max_kpa:.2f} kPa" for c in r.cycles)
        lines.append(f"  {res.param} = {r.value:<12.6g} {eq}  cycles: {cyc or '-'}")
    lines.append("hopf: " + (", ".join(f"{h.value:.6g} ({h.kind}, l1 = {h.l1:.3g})" for h in res.hopf) or "none"))
    if args.no_cycles:   # not searched: "none" would claim there is no fold
        lines.append("lpc (fold of limit cycles): not computed (--no-cycles)")
        payload["lpc"] = None
    else:
        lines.append("lpc (fold of limit cycles): " + (", ".join(f"{v:.6g}" for v in res.lpc) or "none"))
    lines += [f"note: {n}" for n in res.notes]
    if args.confirm:
        payload["transients"], more = _confirm_bifurcation(args, system, res)
        lines += more

    def fig():
        from analog.studies.figures import bifurcation_figure
        return bifurcation_figure(res, f"{args.model} model, Q_in = {system.q_in_slpm:g} SLPM: sweep in {res.param}")
    return _emit(args, payload, "\n".join(lines), fig, "bifurcation")


def _inflows(args):
    """The inflow grid of ``--qmin/--qmax/--n`` (SLPM), checked."""
    import numpy as np
    if not args.qmax > args.qmin or args.qmin < 0:
        raise ParameterError(f"qmin/qmax: need 0 <= --qmin < --qmax, got {args.qmin:g} and {args.qmax:g}")
    if args.n < 2:
        raise ParameterError(f"n: the number of inflows must be >= 2, got {args.n}")
    return np.linspace(args.qmin, args.qmax, args.n)


def cmd_modes(args) -> int:
    from analog.analysis.design import mode_map, ranges_of, simulated_modes
    from analog.model.params import ValveSystem
    system = _analysis_system(args)
    qs = _inflows(args)
    rows = mode_map(system, qs)
    payload = {"rho": system.valve.rho, "damping": system.valve.damping,
               "rows": [r.as_dict() for r in rows],
               "ranges": {m: ranges_of(rows, m) for m in ("oscillation", "regulation", "open")}}
    lines = [f"modes of the {args.model} model (rho = {system.valve.rho:g}, b = {system.valve.damping:g}) "
             f"for Q_in = {args.qmin:g}..{args.qmax:g} SLPM:"]
    for m in ("oscillation", "regulation", "open"):
        rs = payload["ranges"][m]
        lines.append(f"  {m:11s}: " + (", ".join(f"{a:g}..{b:g}" for a, b in rs) or "none"))
    if args.confirm:
        sims = []
        from tqdm import tqdm
        # a bar on stderr when it is a terminal: each row runs one or two 20 s transients
        for r in tqdm(rows, desc="confirming", unit="inflow", file=sys.stderr, disable=not sys.stderr.isatty()):
            sm = simulated_modes(ValveSystem(system.valve, r.q_in_slpm, system.c0), args.confirm_backend, args.duration)
            sim_osc = sm["closed_start"] == "oscillation"
            sim_reg = sm["regulation_start"] == "regulation"
            agree = (sim_osc == r.oscillation) and (sm["regulation_start"] is None or sim_reg == r.regulation)
            sims.append({"q_in_slpm": r.q_in_slpm, **sm, "agrees": agree})
        payload["simulated"] = sims
        n_ok = sum(s["agrees"] for s in sims)
        lines.append(f"  confirmed by {args.confirm_backend} transients at {n_ok} of {len(sims)} inflows")
        for s in sims:
            if not s["agrees"]:
                lines.append(f"    disagreement at Q_in = {s['q_in_slpm']:g}: {s}")

    def fig():
        from analog.studies.figures import mode_map_figure
        return mode_map_figure([(f"rho = {system.valve.rho:g}", rows)],
                               f"{args.model} model: modes that exist at each inflow")
    return _emit(args, payload, "\n".join(lines), fig, "modes")


def _fmt(v, spec: str) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _confirm_bifurcation(args, system, res) -> tuple[list[dict], list[str]]:
    """Transients at each swept value: from the closed start, whose mode must be one the
    analysis says is stable there (oscillation on a stable cycle, whose Delta p range it must
    reach; or the stable equilibrium's mode), and from beside a stable equilibrium, which must
    stay there (its mode and Delta p)."""
    from tqdm import tqdm

    from analog.analysis.bifurcation import with_parameter
    from analog.backends.simulate import simulate_valve
    from analog.model.params import InitialState
    from analog.results.metrics import compute_metrics
    checks = []
    for r in tqdm(res.rows, desc="confirming", unit="value", file=sys.stderr, disable=not sys.stderr.isatty()):
        s = with_parameter(system, res.param, r.value)
        e = r.equilibrium
        stable_eq = e is not None and e.stable
        stable_cycles = [c for c in r.cycles if c.stable]
        allowed = ({"oscillation"} if stable_cycles else set()) | ({e.branch} if stable_eq else set())
        m = compute_metrics(simulate_valve(s, InitialState.closed(s.valve), args.duration, args.confirm_backend),
                            s.valve)
        c = {"value": r.value, "closed_start": m.mode, "expected": sorted(allowed), "agrees": m.mode in allowed}
        if m.mode == "oscillation" and stable_cycles:
            # the cycle the transient reached: the stable one nearest in Delta p range
            cyc = min(stable_cycles, key=lambda k: abs(k.dp_max_kpa - m.dp_max_kpa))
            c["dp_max_rel_diff"] = abs(m.dp_max_kpa / cyc.dp_max_kpa - 1)
            c["period_rel_diff"] = abs(m.period_s / cyc.period_s - 1)
        if stable_eq:
            mr = compute_metrics(simulate_valve(s, InitialState(e.dp_kpa * 1.001, e.x_mm), args.duration,
                                                args.confirm_backend), s.valve)
            c.update({"equilibrium_start": mr.mode, "dp_equilibrium_abs_diff_kpa": abs(mr.dp_final_kpa - e.dp_kpa)})
            c["agrees"] = c["agrees"] and mr.mode == e.branch
        checks.append(c)
    rel = [c["period_rel_diff"] for c in checks if "period_rel_diff" in c]
    amp = [c["dp_max_rel_diff"] for c in checks if "dp_max_rel_diff" in c]
    dps = [c["dp_equilibrium_abs_diff_kpa"] for c in checks if "dp_equilibrium_abs_diff_kpa" in c]
    lines = [f"confirmed by {args.confirm_backend} transients ({args.duration:g} s, metrics over the last half): "
             f"{sum(c['agrees'] for c in checks)} of {len(checks)} values agree on the modes; cycles' period within "
             f"{_fmt(max(rel, default=None), '.2e')} and Delta p max within {_fmt(max(amp, default=None), '.2e')} "
             f"relative, equilibria's Delta p within {_fmt(max(dps, default=None), '.2e')} kPa"]
    lines += [f"  disagreement at {res.param} = {c['value']:g}: {c}" for c in checks if not c["agrees"]]
    return checks, lines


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
        c = {"q_in_slpm": r.q_in_slpm, "mode": m.mode, "period_s": m.period_s, "t_open_s": m.t_open_s,
             "t_closed_s": m.t_closed_s, "agrees": (m.mode == "oscillation") == r.oscillation}
        if r.oscillation and m.mode == "oscillation":
            c["period_rel_diff"] = abs(m.period_s / r.period_s - 1)
        if r.regulation_stable:
            run = simulate_valve(s, InitialState(r.dp_regulation_kpa * 1.001, _regulation_x(s)), args.duration,
                                 args.confirm_backend)
            mr = compute_metrics(run, s.valve)
            c.update({"regulation_start": mr.mode,
                      "dp_regulation_abs_diff_kpa": abs(mr.dp_final_kpa - r.dp_regulation_kpa)})
            c["agrees"] = c["agrees"] and mr.mode == "regulation"
        checks.append(c)
    rel = [c["period_rel_diff"] for c in checks if "period_rel_diff" in c]
    dps = [c["dp_regulation_abs_diff_kpa"] for c in checks if "dp_regulation_abs_diff_kpa" in c]
    lines = [f"  confirmed by {args.confirm_backend} transients ({args.duration:g} s, metrics over the last half): "
             f"{sum(c['agrees'] for c in checks)} of {len(checks)} inflows agree on the modes; period within "
             f"{_fmt(max(rel, default=None), '.2e')} relative, regulation dp within "
             f"{_fmt(max(dps, default=None), '.2e')} kPa"]
    lines += [f"    disagreement at Q_in = {c['q_in_slpm']:g}: {c}" for c in checks if not c["agrees"]]
    return checks, lines


def _regulation_x(system) -> float:
    from analog.analysis.equilibria import equilibria
    from analog.model.modes import REGULATION
    return next(e.x_mm for e in equilibria(system) if e.branch == REGULATION)


def cmd_inflow(args) -> int:
    from analog.analysis.inflow import inflow_curves
    system = _analysis_system(args)
    res = inflow_curves(system, _inflows(args), _flow_settings(args), not args.no_refine)
    payload = res.as_dict()
    fo, end = res.folds, res.end
    lines = [f"{args.model} model, b = {system.valve.damping:g} N s/mm, against Q_in:",
             "   Q_in    period     f  T_open T_closed  cycle dp [kPa]   dp_reg [kPa]   dp_open [kPa]",
             "  SLPM       [s]  [Hz]     [s]      [s]"]
    for r in res.rows:
        reg = ("-" if r.dp_regulation_kpa is None
               else f"{r.dp_regulation_kpa:7.3f} {'S' if r.regulation_stable else 'U'}")
        opn = "-" if r.dp_open_kpa is None else f"{r.dp_open_kpa:7.3f} {'S' if r.open_stable else 'U'}"
        cyc = "-" if not r.oscillation else f"{r.cycle_dp_min_kpa:.2f}..{r.cycle_dp_max_kpa:.2f}"
        lines.append(f"  {r.q_in_slpm:6.2f} {_fmt(r.period_s, '8.4f'):>9} "
                     f"{_fmt(1 / r.period_s if r.oscillation else None, '5.2f'):>5} "
                     f"{_fmt(r.t_open_s, '7.4f'):>7} {_fmt(r.t_closed_s, '8.4f'):>8}  {cyc:>14}  {reg:>13}  {opn:>14}")
    if res.q_fastest_slpm is not None:
        lines.append(f"fastest oscillation: period {res.period_fastest_s:.5f} s ({1 / res.period_fastest_s:.4f} Hz) "
                     f"at Q_in = {res.q_fastest_slpm:.3f} SLPM")
    if fo.coexistence:
        lines.append(f"folds of Eq. 19: Q+_fold = {fo.q_plus_slpm:.4f} SLPM (regulation ends), "
                     f"Q-_fold = {fo.q_minus_slpm:.4f} SLPM (fully open begins)")
    lines.append("regulation stable at this b for Q_in in " + (", ".join(
        f"{a:.4f}..{b:.4f}" for a, b in res.regulation_stable_slpm) or "none") + " SLPM")
    if end is not None:
        past = "" if end.q_minus_slpm is None else f", {end.q_end_slpm - end.q_minus_slpm:+.6f} SLPM from Q-_fold"
        lines.append(f"oscillation ends at Q_in = {end.q_end_slpm:.6f} SLPM (+-{end.resolution_slpm:.1e}){past}; "
                     f"period at Q-_fold {_fmt(end.period_at_q_minus_s, '.4f')} s")
        lines.append("  approach: " + ", ".join(f"T({d:.0e} below) = {_fmt(t, '.4f')} s"
                                                for d, t in zip(end.approach_slpm, end.approach_period_s)))
        lines.append(f"  dT/d ln(1/distance) = {_fmt(end.log_slope_s, '.4f')} s; 1/lambda_u of the saddle there = "
                     f"{_fmt(None if not end.saddle_lambda_u else 1 / end.saddle_lambda_u, '.4f')} s")
    if args.confirm:
        payload["transients"], more = _confirm_inflow(args, system, res.rows)
        lines += more

    def fig():
        from analog.studies.figures import inflow_figure
        return inflow_figure(res, f"{args.model} model, b = {system.valve.damping:g} N s/mm: modes against Q_in",
                             system.valve)
    return _emit(args, payload, "\n".join(lines), fig, "inflow")


def cmd_fit(args) -> int:
    from analog.analysis.fitting import EXAMPLE_CSV, fit, fit_open_conductance, load_csv
    system = _analysis_system(args)
    data = load_csv(args.data or EXAMPLE_CSV)
    names = [n.strip() for n in args.fields.split(",") if n.strip()]
    if names == ["c_i", "s_inf"] and set(data.mode) == {"open"} and not args.nonlinear:
        res = fit_open_conductance(system.valve, data)
        method = "linear least squares on Q (open branch)"
    else:
        res = fit(system.valve, data, names)
        method = "nonlinear least squares on dp"
    payload = {"data": data.source, "method": method, **res.as_dict()}
    lines = [f"fit of {', '.join(names)} to {data.source} ({method}):"]
    lines += [f"  {k} = {v:.6g}" for k, v in res.values.items()]
    lines.append(f"  rms dp residual = {res.rms_kpa:.4g} kPa over {res.n_used} points"
                 + (f" ({res.n_skipped} open points below the spring's minimum skipped)" if res.n_skipped else ""))

    def fig():
        from analog.studies.figures import fit_figure
        return fit_figure(res.valve, data, f"{args.model} model fitted to {Path(data.source).name}")
    return _emit(args, payload, "\n".join(lines), fig, "fit")


def _sensitivity_point(args, out) -> None:
    """Fill in the operating point the paper gives ``out`` (model, Q_in, rho) where the command
    line leaves it open, so that the default run is the paper's statement."""
    given, sets = getattr(args, "given", set()), dict(args.set)
    if "model" not in given and "model" in out.point:
        args.model = out.point["model"]
    if "qin" not in given and "q_in_slpm" in out.point:
        args.qin = out.point["q_in_slpm"]
    if "rho" not in given and "rho" not in sets and "rho" in out.point:
        args.rho = out.point["rho"]


def cmd_sensitivity(args) -> int:
    from analog.analysis.sensitivity import default_names, make_ranges, output_named, parse_param, sensitivity
    out = output_named(args.output)
    _sensitivity_point(args, out)
    system = _analysis_system(args)
    from analog.analysis.global_sensitivity import check_base_samples
    if args.samples is not None and args.samples < 0:
        raise ParameterError(f"samples: must be >= 0, got {args.samples}")
    samples = args.samples if args.samples is not None else (0 if out.costly else 16)
    check_base_samples(samples)
    if args.seed < 0:
        raise ParameterError(f"seed: must be >= 0, got {args.seed}")
    specs = [parse_param(t) for t in args.param] or [(n, None, None) for n in default_names(args.model, out)]
    ranges = make_ranges(system, args.model, specs)
    from tqdm import tqdm
    with tqdm(desc=f"sensitivity of {out.name}", unit="eval", file=sys.stderr, leave=False,
              disable=not sys.stderr.isatty()) as bar:
        def progress(done, total):
            bar.total = total
            bar.update(done - bar.n)
        res = sensitivity(system, out, ranges, samples, args.seed, _flow_settings(args), progress)
    v = system.valve
    payload = {"model": args.model, "q_in_slpm": system.q_in_slpm, "damping": v.damping, "rho": v.rho,
               "psi_per_mm": v.psi_per_mm, "c0": system.c0, "meaning": out.meaning, **res.as_dict()}
    u = res.unit
    point = [f"{args.model} model"] + [text for key, text in (
        ("q_in_slpm", f"Q_in = {system.q_in_slpm:g} SLPM"), ("damping", f"b = {v.damping:g} N s/mm"),
        ("rho", f"rho = {v.rho:g}")) if key not in out.ignores]   # only what the output depends on
    lines = [f"sensitivity of {out.symbol} ({out.meaning}), " + ", ".join(point),
             f"  nominal {res.nominal_value:.6g} {u}; over the box {res.minimum:.6g} .. {res.maximum:.6g} {u} "
             f"({res.n_evaluations} evaluations, {res.n_failed} without a value, {res.seconds:.1f} s)"]
    if out.paper_says:
        lines.append(f"  the paper: {out.paper_says}")
    lines.append(f"  {'parameter':11s} {'interval':>22s}  {'y(lo)':>9s} {'y(hi)':>9s} {'span':>9s} {'share':>6s}  "
                 f"{'dy/dp':>10s} {'+-':>7s} {'d ln y/d ln p':>13s} {'x half-width':>12s}")
    ranked = sorted(res.effects, key=lambda e: -(e.span if math.isfinite(e.span) else -1))
    for e in ranked:
        lines.append(f"  {e.name:11s} {f'{e.lo:.6g}..{e.hi:.6g}':>22s}  {_fmt(e.y_lo, '.5g'):>9} "
                     f"{_fmt(e.y_hi, '.5g'):>9} "
                     f"{_fmt(e.span, '.4g'):>9} {_fmt(e.share_of_range, '.3f'):>6}  {_fmt(e.derivative, '.4g'):>10} "
                     f"{_fmt(e.derivative_error, '.1g'):>7} {_fmt(e.elasticity, '.3f'):>13} "
                     f"{_fmt(e.change_per_half_width, '+.4g'):>12}")
    if res.n_base:
        lines += _global_lines(res, ranked)
    lines.append("  intervals: " + "; ".join(f"{e.name}: {e.source}" for e in res.effects))
    lines.append(f"  dominant: {res.dominant} (one-at-a-time span)"
                 + ("" if res.dominant_total is None else f"; by the total Sobol' index: {res.dominant_total}")
                 + ("" if res.dominant_morris is None else f"; by Morris mu*: {res.dominant_morris}"))
    lines.append("  extremes: min at " + ", ".join(f"{k}={x:.6g}" for k, x in res.at_minimum.items())
                 + "; max at " + ", ".join(f"{k}={x:.6g}" for k, x in res.at_maximum.items()))
    lines.append(f"  method: {res.method}")

    def fig():
        from analog.studies.sensitivity_plot import sensitivity_figure
        return sensitivity_figure(res, f"{args.model} model: sensitivity of {out.symbol} [{u}] to "
                                       f"{', '.join(r.name for r in ranges)}")
    return _emit(args, payload, "\n".join(lines), fig, "sensitivity")


def _global_lines(res, ranked) -> list[str]:
    """The table of the global indices (Sobol' S1, ST with their interval half-widths, Morris
    mu* with its half-width and sigma), in the order of the one-at-a-time table."""
    ci = f"{100 * res.conf_level:g} %"
    lines = [f"  global, each parameter uniform over its interval: Sobol' (base N = {res.n_base}, "
             f"{res.n_saltelli} points; +- the {ci} interval), Morris ({res.n_base} trajectories, {res.n_morris} "
             f"points; mu*, sigma in {res.unit} per full interval)"]
    if res.global_note:
        lines.append(f"  {res.global_note}")
    lines.append(f"  {'parameter':11s} {'S1':>7s} {'+-':>6s} {'ST':>7s} {'+-':>6s}  {'mu*':>10s} {'+-':>8s} "
                 f"{'sigma':>10s}")
    for e in ranked:
        lines.append(f"  {e.name:11s} {_fmt(e.s1, '.3f'):>7} {_fmt(e.s1_conf, '.3f'):>6} {_fmt(e.st, '.3f'):>7} "
                     f"{_fmt(e.st_conf, '.3f'):>6}  {_fmt(e.mu_star, '.4g'):>10} {_fmt(e.mu_star_conf, '.2g'):>8} "
                     f"{_fmt(e.sigma, '.4g'):>10}")
    return lines


def cmd_figures(args) -> int:
    from analog.studies.figures import FIGURES, write_figures
    only = [s.strip() for s in args.only.split(",")] if args.only else None
    if only:
        unknown = sorted(set(only) - set(FIGURES))
        if unknown:
            raise ParameterError(f"only: unknown figure(s) {unknown}; known: {sorted(FIGURES)}")
    written = write_figures(Path(args.out), only)
    for path in written:
        print(f"wrote {path}")
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    # the valve and --duration (the length of --confirm's or a CIRCUIT's transients) only: the
    # analyses integrate with their own settings (--cycle-rtol) from their own starts, so the
    # solver and start flags are not offered (and argparse refuses them in one line)
    from analog.cli.common import add_valve_args
    add_valve_args(p)
    p.add_argument("--psi", type=_number, default=None, help="psi, 1/mm (same as --set psi_per_mm=...)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--out", default=None, help="folder for <analysis>.json and <analysis>.png")
    p.add_argument("--cycle-rtol", type=_number, default=1e-9,
                   help="rtol = atol of the cycle integrations (default 1e-9)")


def register(sub) -> None:
    """Add ``analyze`` (with its eight analyses) and ``figures`` to the ``analog`` parser."""
    ana = sub.add_parser("analyze", help="phase-plane analysis: equilibria, stability, cycles, bifurcations, modes, "
                                         "inflow, sensitivity, fit")
    what = ana.add_subparsers(dest="analysis", required=True)
    p = what.add_parser("equilibria", help="equilibria for Q_in, their Jacobian and kind; folds of the curve "
                                           "(or, with CIRCUIT, the steady states of any circuit or scene)")
    _common(p)
    add_circuit_args(p)
    p.set_defaults(func=cmd_equilibria)
    p = what.add_parser("stability", help="minimum damping of Eq. 35 and the stable regulation inflows (Fig. 7) "
                                          "(or, with CIRCUIT, the steady states of a circuit and their eigenvalues)")
    _common(p)
    add_circuit_args(p)
    p.set_defaults(func=cmd_stability)
    p = what.add_parser("cycles", help="stable and unstable limit cycles (Poincare section)")
    _common(p)
    p.add_argument("--scan", type=int, default=0, metavar="N",
                   help="scan the section at N points for every cycle (default: iterate for the principal ones)")
    p.add_argument("--confirm", action="store_true", help="also run both back ends from the closed start")
    p.set_defaults(func=cmd_cycles)
    from analog.cli import continuation
    continuation.add_arguments(what.add_parser(
        "continuation", help="trace equilibria in a parameter (folds, Hopf points, boundaries) and, with --param2, "
                             "the Hopf and fold curves in two (any circuit or the single valve)"))
    from analog.cli import cycle
    cycle.register(what)   # ``analyze cycle CIRCUIT``: the periodic orbit of any circuit (cli/cycle.py)
    p = what.add_parser("bifurcation", help="sweep a parameter: Hopf points (hopf) and folds of limit cycles (lpc)")
    _common(p)
    p.add_argument("--param", default="damping", help="damping, qin, psi, rho or any valve field")
    p.add_argument("--values", default=None, help="comma-separated parameter values")
    p.add_argument("--from", dest="start_value", type=_number, default=None, help="first value")
    p.add_argument("--to", dest="stop_value", type=_number, default=None, help="last value")
    p.add_argument("--n", type=int, default=10, help="number of values (default 10)")
    p.add_argument("--no-cycles", action="store_true", help="equilibria and Hopf points only")
    p.add_argument("--confirm", action="store_true", help="check each value by transients (see --confirm-backend)")
    p.add_argument("--confirm-backend", choices=("scipy", "compiled", "spice"), default="compiled",
                   help="back end of the confirming transients (default compiled, the fast one)")
    p.add_argument("--param2", default=None,
                   help="a second parameter: trace the Hopf and LPC curves in the (param2, param) plane by "
                        "dense bracketing over the mode-existence map (e.g. --param damping --param2 qin)")
    p.add_argument("--values2", default=None, help="comma-separated values of --param2")
    p.add_argument("--from2", type=_number, default=None, help="first value of --param2")
    p.add_argument("--to2", type=_number, default=None, help="last value of --param2")
    p.add_argument("--n2", type=int, default=8, help="number of values of --param2 (default 8)")
    p.set_defaults(func=cmd_bifurcation)
    p = what.add_parser("modes", help="which of oscillation, regulation and fully open exist per Q_in (Fig. 17D)")
    _common(p)
    p.add_argument("--qmin", type=_number, default=1.0, help="lowest inflow, SLPM (default 1)")
    p.add_argument("--qmax", type=_number, default=40.0, help="highest inflow, SLPM (default 40)")
    p.add_argument("--n", type=int, default=40, help="number of inflows (default 40)")
    p.add_argument("--confirm", action="store_true", help="confirm each row by transients (see --confirm-backend)")
    p.add_argument("--confirm-backend", choices=("scipy", "compiled", "spice"), default="scipy",
                   help="back end of the confirming transients (default scipy; compiled is the fast one)")
    p.set_defaults(func=cmd_modes)
    p = what.add_parser("inflow", help="period, partial cycle times and pressures against Q_in; where oscillation ends")
    _common(p)
    p.add_argument("--qmin", type=_number, default=1.0, help="lowest inflow, SLPM (default 1)")
    p.add_argument("--qmax", type=_number, default=35.0, help="highest inflow, SLPM (default 35)")
    p.add_argument("--n", type=int, default=35, help="number of inflows (default 35)")
    p.add_argument("--no-refine", action="store_true",
                   help="the grid only: no refinement of the fastest oscillation or of the end of oscillation")
    p.add_argument("--confirm", action="store_true", help="check each row by transients (see --confirm-backend)")
    p.add_argument("--confirm-backend", choices=("scipy", "compiled", "spice"), default="compiled",
                   help="back end of the confirming transients (default compiled)")
    p.set_defaults(func=cmd_inflow)
    p = what.add_parser("sensitivity", help="range, local derivatives, Sobol' and Morris indices and dominant "
                                            "parameter of an output over the rounding intervals of the printed "
                                            "constants (or given ranges)")
    _common(p)
    from analog.analysis.sensitivity_points import OUTPUT_POINTS   # not the analysis: no numpy, scipy for a parser
    p.add_argument("--output", choices=sorted(OUTPUT_POINTS), default="psi_cusp",
                   help="the output (default psi_cusp); where --model/--qin/--rho are not given, the paper's "
                        "point for it: " + "; ".join(f"{k}: {', '.join(f'{a}={b}' for a, b in point.items())}"
                                                     for k, point in OUTPUT_POINTS.items()))
    p.add_argument("--param", action="append", default=[], metavar="NAME[=LO:HI]",
                   help="a parameter to vary (repeatable), over LO..HI or the rounding interval of its printed "
                        "value (default: every constant the model's table prints that the output depends on)")
    p.add_argument("--samples", type=int, default=None,
                   help="base N of the global indices, 0 or a power of 2 >= 4: Saltelli's N (d + 2) points for "
                        "Sobol' S1, ST and N Morris trajectories (default 16; 0, none, for period and lpc)")
    p.add_argument("--seed", type=int, default=0, help="seed of the Sobol' and Morris samples (default 0)")
    p.set_defaults(func=cmd_sensitivity)
    p = what.add_parser("fit", help="fit the conductance (or any fields) to dp(Q_out) data from CSV")
    _common(p)
    p.add_argument("--data", default=None, help="CSV with q_out_slpm, dp_kpa[, mode] (default: the example)")
    p.add_argument("--fields", default="c_i,s_inf", help="comma-separated valve fields to fit")
    p.add_argument("--nonlinear", action="store_true", help="use the nonlinear fit even for c_i, s_inf")
    p.set_defaults(func=cmd_fit)
    from analog.cli import basins
    basins.register(what)
    fig = sub.add_parser("figures", help="regenerate the model figures of the paper as PNG files")
    fig.add_argument("--out", required=True, help="folder for the PNG files")
    fig.add_argument("--only", default=None, help="comma-separated figure names, e.g. 5,7,9")
    fig.set_defaults(func=cmd_figures)


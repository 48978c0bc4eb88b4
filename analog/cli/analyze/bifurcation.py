"""``analog analyze bifurcation``: a sweep in one parameter (Hopf points, folds of limit cycles,
``--confirm`` by transients) or, with ``--param2``, the diagram in two: by default the curves
traced by continuation (Hopf, folds of equilibria and of cycles, grazing cycles, with their
codimension-two points) over a mode map from compiled batches; with ``--method grid`` the older
dense bracketing at sampled values of the second parameter (for cross-checks)."""

from __future__ import annotations

import sys

from analog.backends import registry
from analog.cli.analyze.common import add_analysis_args, analysis_system, confirm_header, emit, flow_settings, worst
from analog.cli.common import number
from analog.model.params import ParameterError

#: the mode map's default resolution beneath the traced curves (columns x rows): one compiled
#: batch of 1200 runs, a few seconds
MAP_N, MAP_N2 = 40, 30


def register(what) -> None:
    """Add ``bifurcation`` to the ``analog analyze`` sub-parsers."""
    p = what.add_parser("bifurcation", help="sweep a parameter: Hopf points (hopf) and folds of limit cycles (lpc)")
    add_analysis_args(p)
    p.add_argument("--param", default="damping", help="damping, qin, psi, rho or any valve field")
    p.add_argument("--values", default=None, help="comma-separated parameter values")
    p.add_argument("--from", dest="start_value", type=number, default=None, help="first value")
    p.add_argument("--to", dest="stop_value", type=number, default=None, help="last value")
    p.add_argument(
        "--n",
        type=int,
        default=None,
        help="number of values (default 10; with --param2 the mode map's columns, default "
        f"{MAP_N} for the traced curves, 10 for --method grid)",
    )
    p.add_argument("--no-cycles", action="store_true", help="equilibria and Hopf points only")
    p.add_argument("--confirm", action="store_true", help="check each value by transients (see --confirm-backend)")
    p.add_argument(
        "--confirm-backend",
        choices=registry.names(),
        default="compiled",
        help="back end of the confirming transients (default compiled, the fast one)",
    )
    p.add_argument(
        "--param2",
        default=None,
        help="a second parameter: the Hopf, fold, fold-of-cycles and grazing curves in the (param2, "
        "param) plane over the map of the modes that exist (e.g. --param damping --param2 qin); "
        "the model's own value of param2 (e.g. --qin) must lie in its range",
    )
    p.add_argument(
        "--method",
        choices=("continuation", "grid"),
        default="continuation",
        help="with --param2: trace the curves by continuation (default) or bracket them at --n2 "
        "sampled values of param2 (grid, the older method, for cross-checks)",
    )
    p.add_argument("--values2", default=None, help="comma-separated values of --param2")
    p.add_argument("--from2", type=number, default=None, help="first value of --param2")
    p.add_argument("--to2", type=number, default=None, help="last value of --param2")
    p.add_argument(
        "--n2",
        type=int,
        default=None,
        help=f"number of values of --param2 (the mode map's rows: default {MAP_N2}; 8 for --method grid)",
    )
    p.set_defaults(func=cmd_bifurcation)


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


def _values(args, system, n_default: int = 10) -> list[float]:
    """The grid of ``--param`` (``--n`` values, default ``n_default``)."""
    n = n_default if args.n is None else args.n
    return _grid(system, args.param, args.values, args.start_value, args.stop_value, n, ("values", "from", "to", "n"))


def _values2(args, system, n_default: int = 8) -> list[float]:
    """The grid of ``--param2``: ``--values2``, or ``--from2/--to2/--n2`` (log-spaced for damping)."""
    n = n_default if args.n2 is None else args.n2
    return _grid(system, args.param2, args.values2, args.from2, args.to2, n, ("values2", "from2", "to2", "n2"))


def cmd_two_parameter(args) -> int:
    """``analyze bifurcation --param2``: the diagram in two parameters (traced curves, or
    ``--method grid``'s bracketing) over the mode-existence map."""
    from analog.analysis.bifurcation import parameter_name

    system = analysis_system(args)
    # a wrong name is refused as --param2's, and the same parameter twice, before any grid
    if parameter_name(args.param2, "param2") == parameter_name(args.param):
        raise ParameterError(f"param2: must differ from param, both are {parameter_name(args.param)}")
    if args.confirm or args.no_cycles:
        raise ParameterError("param2: --confirm and --no-cycles apply to a one-parameter sweep")
    if args.method == "grid":
        return _grid_two_parameter(args, system)
    return _traced_two_parameter(args, system)


def _traced_two_parameter(args, system) -> int:
    """The default: curves by continuation (``analysis.continuation.plane``) over the map."""
    from analog.analysis.continuation.plane import CURVES, bifurcation_plane

    values, values2 = _values(args, system, MAP_N), _values2(args, system, MAP_N2)
    if len(values) < 2 or len(values2) < 2:
        raise ParameterError("n/n2: the traced curves need a range: at least 2 values of each parameter")
    plane = bifurcation_plane(
        system, args.param, min(values), max(values), args.param2, min(values2), max(values2), values, values2
    )
    run = plane.run
    lines = [f"{run.param} x {run.param2} at {_fixed_text(system, plane)} ({plane.method()})"]
    for kind, name in CURVES.items():
        found = plane.curves(kind)
        if not found:
            lines.append(f"{name}: none traced")
            continue
        lines.append(
            f"{name}: {len(found)} curve{'s' if len(found) > 1 else ''} (each traced both ways from the "
            f"point where it was found)"
        )
        for b in found:
            xs = [pt[run.param] for pt in b.points]
            ys = [pt[run.param2] for pt in b.points]
            lines.append(
                f"  {len(b.points)} points, {run.param} {min(xs):.6g}..{max(xs):.6g}, "
                f"{run.param2} {min(ys):.6g}..{max(ys):.6g}: {b.status}" + (f" ({b.message})" if b.message else "")
            )
    for b in run.branches:  # the branches at param2's own value that the curves start from
        if b.kind in CURVES or not b.points:
            continue
        xs = [pt[run.param] for pt in b.points]
        lines.append(
            f"{b.kind} branch at {run.param2} = {b.points[0][run.param2]:g}: {len(b.points)} points, "
            f"{run.param} {min(xs):.6g}..{max(xs):.6g}, special points "
            f"{', '.join(sp['type'] for sp in b.special) or 'none'}: {b.status}"
            + (f" ({b.message})" if b.message and b.status != "done" else "")
        )
    two = plane.codim_two()
    lines.append(
        "codimension two: "
        + (
            ", ".join(
                f"{s['type']} at {run.param} = {s[run.param]:.6g}, {run.param2} = {s[run.param2]:.6g}" for s in two
            )
            or "none met"
        )
    )
    m = plane.modes
    if m is None:
        lines.append("mode map: not drawn (interrupted)")
    else:
        lines.append(
            f"mode map: {len(m.values)} x {len(m.values2)} cells ({run.param} x {run.param2}) in "
            f"{m.wall_s:.1f} s"
            + (f", {m.failed} runs failed" if m.failed else "")
            + (f", {m.unsettled} cells unsettled after {m.duration_s:g} s" if m.unsettled else "")
        )
    lines.append(f"continuation: {run.status} in {run.wall_s:.1f} s" + (f": {run.message}" if run.message else ""))

    def fig():
        from analog.studies.two_parameter_plot import plane_figure

        return plane_figure(
            plane,
            f"{args.model} model, {_fixed_text(system, plane)}: curves traced by "
            f"continuation over the modes that exist",
        )

    from analog.results.files import json_safe

    code = emit(args, json_safe(plane.as_dict()), "\n".join(lines), fig, "bifurcation2")
    if run.status == "interrupted":  # what was traced is printed and written first, as analyze continuation
        print(
            "analog: interrupted: the curves traced so far are printed" + (" and written" if args.out else ""),
            file=sys.stderr,
        )
        return 130
    return code


def _grid_two_parameter(args, system) -> int:
    """``--method grid``: dense bracketing at sampled values of ``--param2``."""
    from analog.analysis.two_parameter import two_parameter_map

    res = two_parameter_map(
        system, args.param, _values(args, system), args.param2, _values2(args, system), flow_settings(args)
    )
    payload = res.as_dict()
    lines = [f"{res.param} x {res.param2} at {_fixed_text(system, res)} ({res.method()})"]
    for name, curve in (("hopf", res.hopf), ("lpc (fold of limit cycles)", res.lpc)):
        lines.append(f"{name}: " + ("none" if not curve else ""))
        for p in curve:
            extra = f"  ({p.kind}, l1 = {p.l1:.3g})" if p.kind else ""
            lines.append(f"  {res.param2} = {p.value2:<10.6g} {res.param} = {p.value:.6g}{extra}")
    lines.append(
        "bautin (l1 changes sign on the Hopf curve): "
        + (", ".join(f"{res.param2} between {a:g} and {b:g}" for a, b in res.bautin) or "none found")
    )
    lines += [f"note: {n}" for n in res.notes]

    def fig():
        from analog.studies.two_parameter_plot import two_parameter_figure

        return two_parameter_figure(
            res,
            f"{args.model} model, {_fixed_text(system, res)}: Hopf and LPC curves "
            f"over the modes that exist\n({res.method()})",
        )

    return emit(args, payload, "\n".join(lines), fig, "bifurcation2")


def _fixed_text(system, res) -> str:
    fixed = []
    if "q_in_slpm" not in (res.param, res.param2):
        fixed.append(f"Q_in = {system.q_in_slpm:g} SLPM")
    if "damping" not in (res.param, res.param2):
        fixed.append(f"b = {system.valve.damping:g} N s/mm")
    return ", ".join(fixed) or "the model's other values"


def cmd_bifurcation(args) -> int:
    """``analyze bifurcation``: the sweep in ``--param`` (its Hopf and LPC values), or with ``--param2`` the curves."""
    from analog.analysis.bifurcation import bifurcations

    if args.param2 is not None:
        return cmd_two_parameter(args)
    if args.values2 or args.from2 is not None or args.to2 is not None or args.n2 is not None:
        raise ParameterError("param2: --values2, --from2, --to2 and --n2 need --param2")
    if "method" in getattr(args, "given", set()):
        raise ParameterError("method: --method chooses how the curves in two parameters are found; it needs --param2")
    system = analysis_system(args)
    values = _values(args, system)
    res = bifurcations(system, args.param, values, flow_settings(args), with_cycles=not args.no_cycles)
    payload = res.as_dict()
    lines = [f"{res.param} sweep over {len(values)} values at Q_in = {system.q_in_slpm:g} SLPM"]
    for r in res.rows:
        e = r.equilibrium
        eq = "no equilibrium" if e is None else f"{e.kind:16s} x = {e.x_mm:.4f} mm"
        cyc = ", ".join(f"{'S' if c.stable else 'U'} {c.dp_min_kpa:.2f}..{c.dp_max_kpa:.2f} kPa" for c in r.cycles)
        lines.append(f"  {res.param} = {r.value:<12.6g} {eq}  cycles: {cyc or '-'}")
    lines.append("hopf: " + (", ".join(f"{h.value:.6g} ({h.kind}, l1 = {h.l1:.3g})" for h in res.hopf) or "none"))
    if args.no_cycles:  # not searched: "none" would claim there is no fold
        lines.append("lpc (fold of limit cycles): not computed (--no-cycles)")
        payload["lpc"] = None
    else:
        lines.append("lpc (fold of limit cycles): " + (", ".join(f"{v:.6g}" for v in res.lpc) or "none"))
    lines += [f"note: {n}" for n in res.notes]
    if args.confirm:
        payload["transients"], more = _confirm_bifurcation(args, system, res)
        lines += more

    def fig():
        from analog.studies.bifurcation_plot import bifurcation_figure

        return bifurcation_figure(res, f"{args.model} model, Q_in = {system.q_in_slpm:g} SLPM: sweep in {res.param}")

    return emit(args, payload, "\n".join(lines), fig, "bifurcation")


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
        m = compute_metrics(
            simulate_valve(s, InitialState.closed(s.valve), args.duration, args.confirm_backend), s.valve
        )
        c = {"value": r.value, "closed_start": m.mode, "expected": sorted(allowed), "agrees": m.mode in allowed}
        if m.mode == "oscillation" and stable_cycles:
            # the cycle the transient reached: the stable one nearest in Delta p range
            cyc = min(stable_cycles, key=lambda k: abs(k.dp_max_kpa - m.dp_max_kpa))
            c["dp_max_rel_diff"] = abs(m.dp_max_kpa / cyc.dp_max_kpa - 1)
            c["period_rel_diff"] = abs(m.period_s / cyc.period_s - 1)
        if stable_eq:
            mr = compute_metrics(
                simulate_valve(s, InitialState(e.dp_kpa * 1.001, e.x_mm), args.duration, args.confirm_backend), s.valve
            )
            c.update({"equilibrium_start": mr.mode, "dp_equilibrium_abs_diff_kpa": abs(mr.dp_final_kpa - e.dp_kpa)})
            c["agrees"] = c["agrees"] and mr.mode == e.branch
        checks.append(c)
    lines = [
        f"{confirm_header(args, checks, 'values')}; cycles' period within {worst(checks, 'period_rel_diff')} "
        f"and Delta p max within {worst(checks, 'dp_max_rel_diff')} relative, equilibria's Delta p within "
        f"{worst(checks, 'dp_equilibrium_abs_diff_kpa')} kPa"
    ]
    lines += [f"  disagreement at {res.param} = {c['value']:g}: {c}" for c in checks if not c["agrees"]]
    return checks, lines

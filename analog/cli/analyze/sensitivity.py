"""``analog analyze sensitivity``: range, local derivatives, global (Sobol' and Morris) indices and
dominant parameter of an output over the rounding intervals of the printed constants (or given
ranges)."""

from __future__ import annotations

import math
import sys

from analog.cli.analyze.common import add_analysis_args, analysis_system, emit, flow_settings, fmt
from analog.model.params import ParameterError


def register(what) -> None:
    """Add ``sensitivity`` to the ``analog analyze`` sub-parsers."""
    p = what.add_parser(
        "sensitivity",
        help="range, local derivatives, Sobol' and Morris indices and dominant "
        "parameter of an output over the rounding intervals of the printed "
        "constants (or given ranges)",
    )
    add_analysis_args(p)
    from analog.analysis.sensitivity_points import OUTPUT_POINTS  # not the analysis: no numpy, scipy for a parser

    p.add_argument(
        "--output",
        choices=sorted(OUTPUT_POINTS),
        default="psi_cusp",
        help="the output (default psi_cusp); where --model/--qin/--rho are not given, the paper's "
        "point for it: "
        + "; ".join(f"{k}: {', '.join(f'{a}={b}' for a, b in point.items())}" for k, point in OUTPUT_POINTS.items()),
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME[=LO:HI]",
        help="a parameter to vary (repeatable), over LO..HI or the rounding interval of its printed "
        "value (default: every constant the model's table prints that the output depends on)",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=None,
        help="base N of the global indices, 0 or a power of 2 >= 4: Saltelli's N (d + 2) points for "
        "Sobol' S1, ST and N Morris trajectories (default 16; 0, none, for period and lpc)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the Sobol' and Morris samples (default 0)")
    p.set_defaults(func=cmd_sensitivity)


def _sensitivity_point(args, out) -> None:
    """Fill in the operating point the paper gives ``out`` (model, Q_in, rho) where the command
    line leaves it open, so that the default run is the paper's statement."""
    given: set[str] = getattr(args, "given", set())
    sets = dict(args.set)
    if "model" not in given and "model" in out.point:
        args.model = out.point["model"]
    if "qin" not in given and "q_in_slpm" in out.point:
        args.qin = out.point["q_in_slpm"]
    if "rho" not in given and "rho" not in sets and "rho" in out.point:
        args.rho = out.point["rho"]


def cmd_sensitivity(args) -> int:
    """``analyze sensitivity``: the output's range and each parameter's effect, in the output's unit."""
    from analog.analysis.sensitivity import default_names, make_ranges, output_named, parse_param, sensitivity

    out = output_named(args.output)
    _sensitivity_point(args, out)
    system = analysis_system(args)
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

    with tqdm(
        desc=f"sensitivity of {out.name}", unit="eval", file=sys.stderr, leave=False, disable=not sys.stderr.isatty()
    ) as bar:

        def progress(done, total):
            bar.total = total
            bar.update(done - bar.n)

        res = sensitivity(system, out, ranges, samples, args.seed, flow_settings(args), progress)
    v = system.valve
    payload = {
        "model": args.model,
        "q_in_slpm": system.q_in_slpm,
        "damping": v.damping,
        "rho": v.rho,
        "psi_per_mm": v.psi_per_mm,
        "c0": system.c0,
        "meaning": out.meaning,
        **res.as_dict(),
    }
    u = res.unit
    point = [f"{args.model} model"] + [
        text
        for key, text in (
            ("q_in_slpm", f"Q_in = {system.q_in_slpm:g} SLPM"),
            ("damping", f"b = {v.damping:g} N s/mm"),
            ("rho", f"rho = {v.rho:g}"),
        )
        if key not in out.ignores
    ]  # only what the output depends on
    lines = [
        f"sensitivity of {out.symbol} ({out.meaning}), " + ", ".join(point),
        f"  nominal {res.nominal_value:.6g} {u}; over the box {res.minimum:.6g} .. {res.maximum:.6g} {u} "
        f"({res.n_evaluations} evaluations, {res.n_failed} without a value, {res.seconds:.1f} s)",
    ]
    if out.paper_says:
        lines.append(f"  the paper: {out.paper_says}")
    lines.append(
        f"  {'parameter':11s} {'interval':>22s}  {'y(lo)':>9s} {'y(hi)':>9s} {'span':>9s} {'share':>6s}  "
        f"{'dy/dp':>10s} {'+-':>7s} {'d ln y/d ln p':>13s} {'x half-width':>12s}"
    )
    ranked = sorted(res.effects, key=lambda e: -(e.span if math.isfinite(e.span) else -1))
    for e in ranked:
        lines.append(
            f"  {e.name:11s} {f'{e.lo:.6g}..{e.hi:.6g}':>22s}  {fmt(e.y_lo, '.5g'):>9} "
            f"{fmt(e.y_hi, '.5g'):>9} "
            f"{fmt(e.span, '.4g'):>9} {fmt(e.share_of_range, '.3f'):>6}  {fmt(e.derivative, '.4g'):>10} "
            f"{fmt(e.derivative_error, '.1g'):>7} {fmt(e.elasticity, '.3f'):>13} "
            f"{fmt(e.change_per_half_width, '+.4g'):>12}"
        )
    if res.n_base:
        lines += _global_lines(res, ranked)
    lines.append("  intervals: " + "; ".join(f"{e.name}: {e.source}" for e in res.effects))
    lines.append(
        f"  dominant: {res.dominant} (one-at-a-time span)"
        + ("" if res.dominant_total is None else f"; by the total Sobol' index: {res.dominant_total}")
        + ("" if res.dominant_morris is None else f"; by Morris mu*: {res.dominant_morris}")
    )
    lines.append(
        "  extremes: min at "
        + ", ".join(f"{k}={x:.6g}" for k, x in res.at_minimum.items())
        + "; max at "
        + ", ".join(f"{k}={x:.6g}" for k, x in res.at_maximum.items())
    )
    lines.append(f"  method: {res.method}")

    def fig():
        from analog.studies.sensitivity_plot import sensitivity_figure

        return sensitivity_figure(
            res, f"{args.model} model: sensitivity of {out.symbol} [{u}] to {', '.join(r.name for r in ranges)}"
        )

    return emit(args, payload, "\n".join(lines), fig, "sensitivity")


def _global_lines(res, ranked) -> list[str]:
    """The table of the global indices (Sobol' S1, ST with their interval half-widths, Morris
    mu* with its half-width and sigma), in the order of the one-at-a-time table."""
    ci = f"{100 * res.conf_level:g} %"
    lines = [
        f"  global, each parameter uniform over its interval: Sobol' (base N = {res.n_base}, "
        f"{res.n_saltelli} points; +- the {ci} interval), Morris ({res.n_base} trajectories, {res.n_morris} "
        f"points; mu*, sigma in {res.unit} per full interval)"
    ]
    if res.global_note:
        lines.append(f"  {res.global_note}")
    lines.append(
        f"  {'parameter':11s} {'S1':>7s} {'+-':>6s} {'ST':>7s} {'+-':>6s}  {'mu*':>10s} {'+-':>8s} {'sigma':>10s}"
    )
    for e in ranked:
        lines.append(
            f"  {e.name:11s} {fmt(e.s1, '.3f'):>7} {fmt(e.s1_conf, '.3f'):>6} {fmt(e.st, '.3f'):>7} "
            f"{fmt(e.st_conf, '.3f'):>6}  {fmt(e.mu_star, '.4g'):>10} {fmt(e.mu_star_conf, '.2g'):>8} "
            f"{fmt(e.sigma, '.4g'):>10}"
        )
    return lines

"""``analog analyze fit``: fit the conductance (or any valve fields) to dp(Q_out) data from CSV."""

from __future__ import annotations

from pathlib import Path

from analog.cli.analyze.common import add_analysis_args, analysis_system, emit


def register(what) -> None:
    """Add ``fit`` to the ``analog analyze`` sub-parsers."""
    p = what.add_parser("fit", help="fit the conductance (or any fields) to dp(Q_out) data from CSV")
    add_analysis_args(p)
    p.add_argument("--data", default=None, help="CSV with q_out_slpm, dp_kpa[, mode] (default: the example)")
    p.add_argument("--fields", default="c_i,s_inf", help="comma-separated valve fields to fit")
    p.add_argument("--nonlinear", action="store_true", help="use the nonlinear fit even for c_i, s_inf")
    p.set_defaults(func=cmd_fit)


def cmd_fit(args) -> int:
    """``analyze fit``: the fitted valve fields and the rms dp residual (kPa)."""
    from analog.analysis.fitting import EXAMPLE_CSV, fit, fit_open_conductance, load_csv

    system = analysis_system(args)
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
    lines.append(
        f"  rms dp residual = {res.rms_kpa:.4g} kPa over {res.n_used} points"
        + (f" ({res.n_skipped} open points below the spring's minimum skipped)" if res.n_skipped else "")
    )

    def fig():
        from analog.studies.fit_plot import fit_figure

        return fit_figure(res.valve, data, f"{args.model} model fitted to {Path(data.source).name}")

    return emit(args, payload, "\n".join(lines), fig, "fit")

"""``analog analyze modes``: which of oscillation, regulation and fully open exist at each inflow
(Fig. 17D), with ``--confirm`` checked by transients."""

from __future__ import annotations

import sys

from analog.backends import registry
from analog.cli.analyze.common import add_analysis_args, analysis_system, emit, inflows
from analog.cli.common import number


def register(what) -> None:
    """Add ``modes`` to the ``analog analyze`` sub-parsers."""
    p = what.add_parser("modes", help="which of oscillation, regulation and fully open exist per Q_in (Fig. 17D)")
    add_analysis_args(p)
    p.add_argument("--qmin", type=number, default=1.0, help="lowest inflow, SLPM (default 1)")
    p.add_argument("--qmax", type=number, default=40.0, help="highest inflow, SLPM (default 40)")
    p.add_argument("--n", type=int, default=40, help="number of inflows (default 40)")
    p.add_argument("--confirm", action="store_true", help="confirm each row by transients (see --confirm-backend)")
    p.add_argument(
        "--confirm-backend",
        choices=registry.names(),
        default="scipy",
        help="back end of the confirming transients (default scipy; compiled is the fast one)",
    )
    p.set_defaults(func=cmd_modes)


def cmd_modes(args) -> int:
    """``analyze modes``: the inflow ranges (SLPM) where each mode exists, with ``--confirm`` beside transients."""
    from analog.analysis.design import mode_map, ranges_of, simulated_modes
    from analog.model.params import ValveSystem

    system = analysis_system(args)
    qs = inflows(args)
    rows = mode_map(system, qs)
    payload = {
        "rho": system.valve.rho,
        "damping": system.valve.damping,
        "rows": [r.as_dict() for r in rows],
        "ranges": {m: ranges_of(rows, m) for m in ("oscillation", "regulation", "open")},
    }
    lines = [
        f"modes of the {args.model} model (rho = {system.valve.rho:g}, b = {system.valve.damping:g}) "
        f"for Q_in = {args.qmin:g}..{args.qmax:g} SLPM:"
    ]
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
        from analog.studies.mode_map_plot import mode_map_figure

        return mode_map_figure(
            [(f"rho = {system.valve.rho:g}", rows)], f"{args.model} model: modes that exist at each inflow"
        )

    return emit(args, payload, "\n".join(lines), fig, "modes")

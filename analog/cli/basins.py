"""``analog analyze basins [CIRCUIT] --x VAR=LO:HI:N --y VAR=LO:HI:N``: which attractor each
start of a grid ends on (``analysis.basins``).

Without CIRCUIT: the paper's single valve with the model flags (``--model``, ``--qin``,
``--damping``, ``--rho``, ``--c0``, ``--set``), VAR ``dp0`` (kPa) or ``x0`` (mm), its unstable
limit cycle drawn as the separatrix. With CIRCUIT (a built-in scene, a .toml or a .cir, as
``analyze equilibria CIRCUIT`` takes): VAR is a state such as ``p(chamber)`` or ``x(v1)``, the
inputs frozen at the scene's end (or ``--at T``). ``--json`` prints the map as JSON; ``--out
DIR`` writes ``basins.json`` and ``basins.png``, each atomically, after the whole map is done.
A map that takes more than a second shows the cells run so far as a bar on stderr when it is a
terminal (``--progress/--no-progress`` to choose).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from analog.cli.common import (
    RunBar,
    add_valve_args,
    nonneg,
    out_folder,
    positive,
    refuse,
    tolerance,
    whole_positive,
)

#: flags of the single valve only
SINGLE_VALVE_FLAGS = ("model", "qin", "damping", "rho", "c0", "set", "no_separatrix")
#: the defaults of the map's integration: looser than a single run's (1e-8), since a cell asks
#: only where it ends; the scipy check of the map (``tests/test_basins.py``) holds at these
RTOL, ATOL = 1e-6, 1e-8
#: the longest run of a cell (s) unless --duration says otherwise (single valve)
DURATION_S = 20.0


def add_args(p) -> None:
    """The flags of ``analyze basins``."""
    from analog.analysis.basin_axes import MAX_CELLS_PER_AXIS
    from analog.backends.settings import COMPILED_METHODS

    p.add_argument(
        "circuit",
        nargs="?",
        default=None,
        help="optional: a built-in scene, a scene .toml or a .cir netlist instead of the single valve",
    )
    p.add_argument(
        "--x",
        required=True,
        metavar="VAR=LO:HI:N",
        help=f"the horizontal axis: dp0 (kPa) or x0 (mm) for the single valve, a state such as p(chamber) "
        f"or x(v1) for a CIRCUIT; N in 2..{MAX_CELLS_PER_AXIS}",
    )
    p.add_argument("--y", required=True, metavar="VAR=LO:HI:N", help="the vertical axis, as --x")
    g = add_valve_args(p, duration=False, title="single valve (without CIRCUIT)")
    g.add_argument(
        "--no-separatrix",
        action="store_true",
        help="skip the limit cycles (analysis.cycles, about 3 s): no separatrix drawn",
    )
    c = p.add_argument_group("circuit (with CIRCUIT only)")
    c.add_argument(
        "--at", type=nonneg, default=None, metavar="T", help="freeze the inputs at T s (default: the scene's end)"
    )
    r = p.add_argument_group("integration")
    r.add_argument(
        "--duration",
        type=positive,
        default=None,
        help=f"longest run of a cell, s; a cell not settled by then is 'unsettled' (default {DURATION_S:g} "
        "for the single valve, the scene's duration for a CIRCUIT)",
    )
    r.add_argument("--rtol", type=tolerance, default=RTOL, help=f"relative tolerance (default {RTOL:g})")
    r.add_argument("--atol", type=positive, default=ATOL, help=f"absolute tolerance, kPa and mm (default {ATOL:g})")
    r.add_argument("--max-steps", type=whole_positive, default=None, metavar="N", help="steps of one cell at most")
    r.add_argument(
        "--compiled-method",
        choices=COMPILED_METHODS,
        default="auto",
        help="integrator of every cell (auto: the one the circuit's own start needs)",
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar of the cells run on stderr (default: when stderr is a terminal)",
    )
    p.add_argument("--json", action="store_true", help="print the map as one JSON object")
    p.add_argument("--out", type=out_folder, default=None, help="folder for basins.json and basins.png")


def _settings(args):
    from analog.backends.settings import CompiledSettings

    extra = {} if args.max_steps is None else {"max_steps": args.max_steps}
    return CompiledSettings(rtol=args.rtol, atol=args.atol, method=args.compiled_method, **extra)


def compute(args):
    """(map, title) of the command's flags."""
    from analog.analysis.basins import basins, parse_axis, single_valve_basins

    x, y = parse_axis(args.x, "x"), parse_axis(args.y, "y")
    given: set[str] = getattr(args, "given", set())
    settings = _settings(args)
    if args.circuit is None:
        refuse(given & {"at"}, "without a CIRCUIT (the single valve's inflow is constant)")
        from analog.cli.common import system_from

        system = system_from(args)
        with RunBar("basins", args.progress) as bar:
            res = single_valve_basins(
                system,
                x,
                y,
                args.duration or DURATION_S,
                settings,
                separatrix=not args.no_separatrix,
                progress=bar.update,
            )
        v = system.valve
        title = (
            f"{args.model} model, Q_in = {system.q_in_slpm:g} SLPM, b = {v.damping:g} N s/mm"
            + (f", ρ = {v.rho:g}" if v.rho else "")
            + ": basins of attraction"
        )
        return res, title
    refuse(given & set(SINGLE_VALVE_FLAGS), "to a CIRCUIT (its scene sets the valves and inputs)")
    from analog.cli.scenes import load_target

    scene = load_target(args.circuit)
    t_in = scene.duration_s if args.at is None else args.at
    with RunBar("basins", args.progress) as bar:
        res = basins(scene.circuit, x, y, args.duration or scene.duration_s, t_in, settings, progress=bar.update)
    return res, f"{scene.name}, inputs at t = {t_in:g} s: basins of attraction"


def text(res, title: str) -> str:
    """The map as text: axes, each attractor with its cells, unsettled/failed, cost."""
    v = res.valve_names
    lines = [
        f"{title}",
        f"  grid: {res.x.name} {res.x.lo:g}..{res.x.hi:g} ({res.x.n}) x {res.y.name} {res.y.lo:g}..{res.y.hi:g} "
        f"({res.y.n}) = {res.cells.size} cells; each run until settled, at most {res.duration_s:g} s "
        f"({res.method}, rtol {res.settings.rtol:g})",
    ]
    for i, a in enumerate(res.attractors):
        if a.kind == "steady":
            where = ", ".join(f"{n} = {s:.4g}" for n, s in zip(res.state_names, a.state))
            lines.append(f"  #{i} steady {a.label(v)}: {a.cells} cells; {a.steady_kind} at {where}")
        else:
            dps = ", ".join(
                f"{'Δp' if len(v) == 1 else n + ' Δp'} {lo:.3f}..{hi:.3f} kPa"
                for n, lo, hi in zip(v, a.dp_min_kpa, a.dp_max_kpa)
            )
            lines.append(f"  #{i} cycle {a.label(v)}: {a.cells} cells; period {a.period_s:.4f} s, {dps}")
    counts = res.counts()
    lines.append(f"  unsettled: {counts['unsettled']} cells, failed: {counts['failed']} cells")
    if res.separatrix is not None:
        s = res.separatrix
        lines.append(
            f"  separatrix: the unstable limit cycle, Δp {s.dp_min_kpa:.3f}..{s.dp_max_kpa:.3f} kPa, "
            f"x {s.x_min_mm:.3f}..{s.x_max_mm:.3f} mm, period {s.period_s:.4f} s"
            + (" (slides along x_open)" if s.sliding else "")
        )
    med = res.settle_summary()["median"]
    lines.append(
        f"  wall {res.wall_s:.2f} s, {res.steps} steps; "
        + ("no cell settled" if med is None else f"settled after {med:.3g} s (median)")
    )
    return "\n".join(lines)


def cmd_basins(args) -> int:
    """``analyze basins``: compute the map, print text or JSON, write DIR's files last."""
    from analog.results.files import to_json

    res, title = compute(args)
    payload = res.as_dict()
    body = to_json(payload)
    if args.out:
        from analog.results.files import write_atomic
        from analog.studies.basins_plot import basins_figure
        from analog.results.plots import to_png

        png = to_png(basins_figure(res, title))  # both rendered before either is written
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "basins.json", body + "\n")
        write_atomic(out / "basins.png", png)
    print(body if args.json else text(res, title))
    return 0


def register(what) -> None:
    """Add ``basins`` to ``analog analyze``'s sub-commands."""
    p = what.add_parser(
        "basins",
        help="basins of attraction: which attractor (regulation, oscillation, ...) each "
        "start of a two-variable grid ends on",
    )
    add_args(p)
    p.set_defaults(func=cmd_basins)

"""``analog analyze continuation [CIRCUIT] --param NAME --from A --to B [--param2 ...]``.

Equilibria traced in one parameter with their folds (LP), Hopf points (H, with l1) and
boundary equilibria (BEB); with ``--param2``, the Hopf and fold curves in two parameters with
their codimension-two points (BT, GH, CP). Without CIRCUIT the single valve of the model flags;
with one, a built-in scene, a scene .toml or a .cir netlist, its inputs frozen at the end of the
scene (or ``--at T``). docs/continuation.md explains the method and the output.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from analog.cli.common import assignment, nonneg, number, positive, unit_interval, whole_positive
from analog.model.params import ParameterError


def add_arguments(p) -> None:
    """The flags of ``analyze continuation``."""
    p.add_argument(
        "circuit",
        nargs="?",
        default=None,
        help="optional: a built-in scene, a scene .toml or a .cir netlist (parameters named "
        "ELEMENT__FIELD, e.g. v1__damping); without it the single valve of the model flags",
    )
    c = p.add_argument_group("continuation")
    c.add_argument(
        "--param",
        required=True,
        help="the parameter traced: for the single valve q_in_slpm (qin), "
        "damping (b), rho, psi_per_mm (psi), c0 or any valve field; for a CIRCUIT ELEMENT__FIELD",
    )
    c.add_argument("--from", dest="lo", type=number, required=True, help="start of its range (field units)")
    c.add_argument("--to", dest="hi", type=number, required=True, help="end of its range")
    c.add_argument("--param2", default=None, help="a second parameter: Hopf and fold curves in both")
    c.add_argument("--from2", dest="lo2", type=number, default=None, help="start of param2's range")
    c.add_argument("--to2", dest="hi2", type=number, default=None, help="end of param2's range")
    c.add_argument(
        "--cycles",
        action="store_true",
        help="also continue the stable cycles that transients find at both ends of the range, by "
        "shooting: period, Floquet multipliers, folds (LPC), period doubling (PD), torus (NS) "
        "and grazing (GR) points",
    )
    c.add_argument(
        "--max-step",
        type=positive,
        default=None,
        metavar="H",
        help="largest step in scaled arclength (1 = 1/50 of the range; default 1)",
    )
    c.add_argument(
        "--max-points", type=whole_positive, default=None, metavar="N", help="most points of one branch (default 2000)"
    )
    c.add_argument(
        "--at",
        type=nonneg,
        default=None,
        metavar="T",
        help="with CIRCUIT: freeze its inputs at T s (default the end of the scene)",
    )
    c.add_argument("--json", action="store_true", help="print the JSON instead of the text summary")
    c.add_argument("--out", default=None, metavar="DIR", help="write continuation.json and continuation.png")
    m = p.add_argument_group("single valve (without CIRCUIT)")
    m.add_argument("--model", choices=("initial", "modified"), default="initial", help="preset (default initial)")
    m.add_argument("--qin", type=nonneg, default=4.0, help="inflow Q_in, SLPM (default 4)")
    m.add_argument("--damping", type=positive, default=20.0, help="damping b, N s/mm (default 20)")
    m.add_argument("--rho", type=unit_interval, default=None, help="Eq. 37 factor, 0..1 (default the preset's)")
    m.add_argument("--c0", type=positive, default=0.06, help="chamber capacitance, SLPM s/kPa (default 0.06)")
    m.add_argument("--psi", type=positive, default=None, help="psi, 1/mm (same as --set psi_per_mm=...)")
    m.add_argument(
        "--set",
        type=assignment,
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override any valve parameter (repeatable)",
    )
    p.set_defaults(func=cmd_continuation)


_SINGLE_VALVE_FLAGS = ("model", "qin", "damping", "rho", "c0", "psi", "set")


def _settings(args):
    from analog.analysis.continuation.core import Settings

    base = Settings()
    return Settings(
        h0=base.h0, h_min=base.h_min, h_max=args.max_step or base.h_max, max_points=args.max_points or base.max_points
    )


def _run(args):
    from analog.analysis.continuation.run import continue_circuit, continue_single_valve
    from analog.cli.common import refuse

    given: set[str] = getattr(args, "given", set())
    if args.circuit is None:
        refuse(given & {"at"}, "with a CIRCUIT (it freezes the circuit's inputs)")
        from analog.cli.common import system_from

        system = system_from(args)
        if args.psi is not None:
            from analog.model.vocabulary import with_values

            system = with_values(system, {"psi_per_mm": args.psi})
        return continue_single_valve(
            system,
            args.param,
            args.lo,
            args.hi,
            param2=args.param2,
            lo2=args.lo2,
            hi2=args.hi2,
            settings=_settings(args),
            cycles=args.cycles,
        )
    refuse(given & set(_SINGLE_VALVE_FLAGS), "without a CIRCUIT (the scene sets its circuit)")
    from analog.cli.scenes import load_target

    scene = load_target(args.circuit)
    t_s = scene.duration_s if args.at is None else args.at
    return continue_circuit(
        scene.circuit,
        args.param,
        args.lo,
        args.hi,
        name2=args.param2,
        lo2=args.lo2,
        hi2=args.hi2,
        t_s=t_s,
        title=f"scene {scene.name}",
        settings=_settings(args),
        cycles=args.cycles,
    )


def _fmt(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.6g}"


def summary_text(run) -> str:
    """The text summary: each branch and its special points."""
    lines = [
        f"continuation of the {run.circuit} in {run.param} over {_fmt(run.range[0])} .. {_fmt(run.range[1])}"
        + (f", curves in {run.param2} over {_fmt(run.range2[0])} .. {_fmt(run.range2[1])}" if run.param2 else "")
        + f": {len(run.branches)} branches, {run.status}{' (' + run.message + ')' if run.message else ''}, "
        f"{run.wall_s:.1f} s"
    ]
    for i, b in enumerate(run.branches):
        valves = ", ".join(f"{k} {v}" for k, v in b.branches.items())
        span = [p[run.param] for p in b.points]
        if not span:
            lines.append(f"[{i}] {b.kind}: no points; {b.status}: {b.message}")
            continue
        what = f" ({valves})" if valves else ""
        if b.kind in ("cycle", "grazing", "lpc"):
            periods = [p["period_s"] for p in b.points]
            what = f", period {_fmt(min(periods))} .. {_fmt(max(periods))} s"
        span2 = ""
        if b.param2 and b.points and run.param2 in b.points[0]:
            values2 = [p[run.param2] for p in b.points]
            span2 = f", {run.param2} {_fmt(min(values2))} .. {_fmt(max(values2))}"
        lines.append(
            f"[{i}] {b.kind}{what}: {len(b.points)} points, {run.param} {_fmt(min(span))} .. "
            f"{_fmt(max(span))}{span2}; {b.status}: {b.message}"
        )
        for s in b.special:
            where = f"{run.param} = {_fmt(s[run.param])}" + (
                f", {run.param2} = {_fmt(s[run.param2])}" if run.param2 else ""
            )
            state = ", ".join(f"{k} = {_fmt(v)}" for k, v in s["state"].items())
            extra = ""
            if s["type"] == "H":
                extra = f"; {s['kind']}, l1 = {_fmt(s['l1'])}, period {_fmt(s['period_s'])} s"
            elif "period_s" in s and b.kind == "cycle":
                extra = f"; period {_fmt(s['period_s'])} s" + (f", {s['valve']}" if s.get("valve") else "")
            elif s["type"] == "BEB":
                extra = f"; {s['valve']} at x_open, " + ("continues on the other side" if s["continues"] else "ends")
            lines.append(f"    {s['type']:4s} {where}  ({state}){extra}")
    return "\n".join(lines)


def _write(out: str, run) -> list[Path]:
    from analog.results.files import json_safe, write_atomic
    from analog.results.plots import to_png
    from analog.studies.continuation_plot import continuation_figure

    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"out: {out} exists and is not a folder")
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "continuation.json", folder / "continuation.png"]
    write_atomic(paths[0], json.dumps(json_safe(run.as_dict()), indent=1) + "\n")
    write_atomic(paths[1], to_png(continuation_figure(run)))
    return paths


def cmd_continuation(args) -> int:
    """Run, print, write; exit 130 after an interrupt (what was traced is written first)."""
    run = _run(args)
    if args.out:
        for path in _write(args.out, run):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        from analog.results.files import json_safe

        print(json.dumps(json_safe(run.as_dict()), indent=1))
    else:
        print(summary_text(run))
    if run.status == "interrupted":
        print(
            "analog: interrupted: the branches traced so far are printed" + (" and written" if args.out else ""),
            file=sys.stderr,
        )
        return 130
    return 0

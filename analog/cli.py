"""Command line: ``analog simulate`` and ``analog netlist``.

User errors (bad flags, values out of range, no equilibrium to start from) exit with status 2
and a one-line message naming the field; a back end that fails exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .params import ParameterError, ValveParams, ValveSystem, preset
from .settings import SCIPY_METHODS, SPICE_METHODS, ScipySettings, SpiceSettings


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _ranged(rule: str, ok):
    """An argparse type: a finite number that satisfies ``ok`` (described by ``rule``), so a
    flag is checked where it enters, even by commands that do not use it."""
    def parse(text: str) -> float:
        value = _number(text)
        if not ok(value):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}")
        return value
    return parse


_positive = _ranged("> 0", lambda v: v > 0)
_nonneg = _ranged(">= 0", lambda v: v >= 0)
_unit = _ranged("in 0..1", lambda v: 0 <= v <= 1)
_tolerance = _ranged("> 0 and < 1", lambda v: 0 < v < 1)


def _out_folder(text: str) -> str:
    """An output folder: a path that is a folder or does not exist yet (never a file, which
    writing into would destroy or fail on half way)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a folder name, got ''")
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    return text


def _assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name.strip(), _number(value)


def _add_model_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("model")
    g.add_argument("--model", choices=("initial", "modified"), default="initial",
                   help="parameter preset: Table 1 (initial) or Table 2 (modified)")
    g.add_argument("--qin", type=_nonneg, default=4.0, help="inflow Q_in, SLPM (default 4)")
    g.add_argument("--damping", type=_positive, default=20.0, help="dome damping b, N s/mm (default 20)")
    g.add_argument("--rho", type=_unit, default=None, help="Eq. 37 minimum-opening factor, 0..1")
    g.add_argument("--c0", type=_positive, default=0.06, help="chamber capacitance, SLPM*s/kPa")
    g.add_argument("--set", type=_assignment, action="append", default=[], metavar="FIELD=VALUE",
                   help="override any valve parameter, e.g. --set psi_per_mm=5 (repeatable)")
    g.add_argument("--duration", type=_positive, default=30.0, help="simulated time, s (default 30)")
    g.add_argument("--start", choices=("closed", "equilibrium"), default="closed",
                   help="closed: dp=0, x=-h0; equilibrium: beside the stable open equilibrium")
    g.add_argument("--dp0", type=_number, default=None, help="initial Delta p, kPa (overrides --start)")
    g.add_argument("--x0", type=_number, default=None, help="initial dome position, mm (overrides --start)")
    s = p.add_argument_group("ngspice")
    s.add_argument("--spice-method", choices=SPICE_METHODS, default="gear")
    s.add_argument("--reltol", type=_tolerance, default=SpiceSettings.reltol)
    s.add_argument("--tstep", type=_positive, default=SpiceSettings.tstep_s, help="TSTEP, s")
    s.add_argument("--tmax", type=_positive, default=SpiceSettings.tmax_s, help="TMAX, s")
    q = p.add_argument_group("scipy")
    q.add_argument("--scipy-method", choices=SCIPY_METHODS, default=ScipySettings.method)
    q.add_argument("--rtol", type=_tolerance, default=ScipySettings.rtol)
    q.add_argument("--atol", type=_positive, default=ScipySettings.atol)


def _system(args) -> ValveSystem:
    overrides = {"damping": args.damping, **dict(args.set)}  # --set damping=... is not silently lost
    if args.rho is not None:
        overrides["rho"] = args.rho
    return ValveSystem(preset(args.model, **overrides), args.qin, args.c0)


def _spice_settings(args) -> SpiceSettings:
    return SpiceSettings(reltol=args.reltol, method=args.spice_method, tstep_s=args.tstep, tmax_s=args.tmax)


def _scipy_settings(args) -> ScipySettings:
    return ScipySettings(method=args.scipy_method, rtol=args.rtol, atol=args.atol)


def summary_row(result, metrics) -> dict:
    """The JSON summary of one back end's run."""
    row = {"backend": result.backend, "status": result.status, "message": result.message}
    row.update(metrics.as_dict())
    row["wall_s"] = result.wall_s
    row["steps"] = result.stats.get("steps")
    row["stats"] = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in result.stats.items()}
    return row


def _table(rows: list[dict]) -> str:
    cols = [("backend", "{}"), ("status", "{}"), ("mode", "{}"), ("period_s", "{:.4f}"),
            ("dp_max_kpa", "{:.3f}"), ("dp_min_kpa", "{:.3f}"), ("x_final_mm", "{:.3f}"),
            ("wall_s", "{:.3f}"), ("steps", "{}")]
    cells = [[name for name, _ in cols]]
    for r in rows:
        cells.append(["-" if r.get(n) is None else f.format(r[n]) for n, f in cols])
    widths = [max(len(c[i]) for c in cells) for i in range(len(cols))]
    return "\n".join("  ".join(c[i].rjust(widths[i]) for i in range(len(cols))) for c in cells)


def cmd_simulate(args) -> int:
    if getattr(args, "scene", None):  # a scene, scene file or hand-written netlist: analog/cli_scenes.py
        from .cli_scenes import simulate_scene
        return simulate_scene(args)
    from .metrics import compute_metrics
    from .simulate import simulate, start_state

    system = _system(args)
    start = start_state(system, args.start, args.dp0, args.x0)
    backends = ("spice", "scipy") if args.backend == "both" else (args.backend,)
    spice, scipy = _spice_settings(args), _scipy_settings(args)
    if args.preset:  # measured solver presets (analog/solver_presets.py) replace the solver flags
        from .solver_presets import solver_preset
        spice, scipy = solver_preset(args.preset).spice, solver_preset(args.preset).scipy
    if args.timeout is not None:  # each back end in an isolated worker: a hang or crash is a status
        from .isolation import simulate_isolated
        results = [simulate_isolated(system, start, args.duration, b, spice, scipy, timeout_s=args.timeout)
                   for b in backends]
    else:
        results = [simulate(system, start, args.duration, b, spice, scipy) for b in backends]
    rows = [summary_row(r, compute_metrics(r, system.valve)) for r in results]
    if args.out:
        from .output import write_run
        title = (f"{args.model} model, Q_in = {system.q_in_slpm:g} SLPM, b = {system.valve.damping:g} N s/mm, "
                 f"start {start.dp_kpa:.3g} kPa / {start.x_mm:.3g} mm")
        write_run(Path(args.out), results, rows, title, system.valve.x_open_mm)
    if args.json:
        print(json.dumps(rows[0] if len(rows) == 1 else rows, indent=2))
    else:
        print(_table(rows))
        for r in rows:
            if r["status"] != "ok":
                print(f"{r['backend']}: {r['message']}", file=sys.stderr)
        if args.out:
            print(f"wrote {args.out}/timeseries.csv, summary.json, plot.png"
                  + (", netlist.cir" if "spice" in backends else ""))
    return 0 if all(r["status"] == "ok" for r in rows) else 1


def cmd_netlist(args) -> int:
    from . import netlist as nl
    if args.lib:
        print(nl.valve_library(), end="")
        return 0
    if args.write_examples:
        for path in nl.write_examples():
            print(f"wrote {path}")
        return 0
    from .simulate import start_state
    system = _system(args)
    start = start_state(system, args.start, args.dp0, args.x0)
    print(nl.system_netlist(system, start, args.duration, _spice_settings(args), measures=True), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``analog`` argument parser."""
    parser = argparse.ArgumentParser(prog="analog", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="run the single-valve circuit in ngspice and/or scipy")
    sim.add_argument("scene", nargs="?", default=None,
                     help="optional: a built-in scene (`analog scenes`), a scene .toml or a .cir netlist; "
                          "the scene then sets circuit, duration and solver settings")
    _add_model_args(sim)
    sim.add_argument("--backend", choices=("spice", "scipy", "both"), default="both")
    sim.add_argument("--out", type=_out_folder, default=None, help="folder for timeseries.csv, summary.json, plot.png, netlist.cir")
    sim.add_argument("--json", action="store_true", help="print JSON instead of a table")
    sim.add_argument("--timeout", type=_positive, default=None, metavar="S",
                     help="run each back end in an isolated worker process, killed after S seconds "
                          "(a hang or crash then ends as status timeout/crashed, exit 1)")
    sim.add_argument("--preset", choices=("fast", "balanced", "accurate"), default=None,
                     help="measured solver presets of `analog bench` for both back ends; "
                          "replaces the ngspice and scipy flags (see docs/accuracy.md)")
    sim.set_defaults(func=cmd_simulate)
    net = sub.add_parser("netlist", help="print the netlist ngspice would run (same flags as simulate)")
    _add_model_args(net)
    net.add_argument("--lib", action="store_true", help="print netlists/valve.lib instead")
    net.add_argument("--write-examples", action="store_true",
                     help="regenerate netlists/valve.lib and the example netlists in netlists/")
    net.set_defaults(func=cmd_netlist)
    # Subcommands of their own modules (analysis, studies): each adds its parsers here.
    from . import cli_analyze, cli_bench, cli_scenes, cli_sweep
    for module in (cli_analyze, cli_bench, cli_scenes, cli_sweep):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``analog`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ParameterError as exc:
        print(f"analog: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""``analog simulate``: the single valve, a scene, a scene file or a hand-written netlist,
through the one run path (``backends.simulate``)."""

from __future__ import annotations

import sys
from pathlib import Path

from analog.cli.commands import command_help
from analog.cli.common import (
    MODEL_FLAGS,
    SOLVER_FLAGS,
    RunBar,
    add_model_args,
    backend_choices,
    backends_of,
    out_folder,
    positive,
    preset_choices,
    refuse,
    solver_settings,
    summary_row,
    system_from,
    table,
)


def cmd_simulate(args) -> int:
    """Run the single valve (model flags) or a scene (positional SCENE) in one or both back ends."""
    given: set[str] = getattr(args, "given", set())
    if getattr(args, "scene", None):  # a scene, scene file or hand-written netlist
        refuse(
            given & set(MODEL_FLAGS + SOLVER_FLAGS),
            "to a scene, which sets its own circuit, duration and solver (a .cir netlist: its .options "
            "and .tran, as in ngspice -b; --preset replaces them, --timeout applies)",
        )
        from analog.cli.scenes import simulate_scene

        return simulate_scene(args)
    from analog.backends.simulate import simulate_valve
    from analog.results.metrics import compute_metrics
    from analog.scenes.single_valve import start_state

    system = system_from(args)
    start = start_state(system, args.start, args.dp0, args.x0)
    if args.out:  # refuse an unwritable or foreign folder before the run, not after it
        from analog.results.files import check_out_folder

        check_out_folder(args.out)
    backends = backends_of(args.backend)
    settings = solver_settings(args, given, backends)
    # --timeout: each back end in an isolated worker, a hang or crash is a status
    results = []
    for b in backends:
        with RunBar(b) as bar:  # shown for a long run on a terminal
            results.append(
                simulate_valve(system, start, args.duration, b, settings, timeout_s=args.timeout, progress=bar.update)
            )
    rows = [summary_row(r, compute_metrics(r, system.valve)) for r in results]
    if args.out:
        from analog.results.files import write_run

        title = (
            f"{args.model} model, Q_in = {system.q_in_slpm:g} SLPM, b = {system.valve.damping:g} N s/mm, "
            f"start {start.dp_kpa:.3g} kPa / {start.x_mm:.3g} mm"
        )
        written = write_run(Path(args.out), results, rows, title, system.valve.x_open_mm)
    if args.json:
        from analog.results.files import to_json

        print(to_json({"runs": rows}))  # the shape of a scene's (docs/api.md): {"runs": [one per back end]}
    else:
        print(table(rows))
        for r in rows:
            if r["status"] != "ok":
                print(f"{r['backend']}: {r['message']}", file=sys.stderr)
        if args.out:
            from analog.results.files import wrote_line

            print(wrote_line(written))
    return 0 if all(r["status"] == "ok" for r in rows) else 1


def register(sub) -> None:
    """Add ``analog simulate`` to the ``analog`` parser."""
    sim = sub.add_parser("simulate", help=command_help("simulate"))
    sim.add_argument(
        "scene",
        nargs="?",
        default=None,
        help="optional: a built-in scene (`analog scenes`), a scene .toml or a .cir netlist; "
        "the scene then sets circuit, duration and solver settings (model and solver "
        "flags are refused; --preset, --timeout, --backend, --out, --json apply)",
    )
    add_model_args(sim)
    sim.add_argument(
        "--backend",
        choices=backend_choices(),
        default="both",
        help="back end(s) to run: spice, scipy, compiled, both (spice and scipy) or all (default: both)",
    )
    sim.add_argument(
        "--out", type=out_folder, default=None, help="folder for timeseries.csv, summary.json, plot.png, netlist.cir"
    )
    sim.add_argument("--json", action="store_true", help="print JSON instead of a table")
    sim.add_argument(
        "--timeout",
        type=positive,
        default=None,
        metavar="S",
        help="run each back end in an isolated worker process, killed after S seconds "
        "(a hang or crash then ends as status timeout/crashed, exit 1)",
    )
    sim.add_argument(
        "--preset",
        choices=preset_choices(),
        default=None,
        help="measured solver presets of `analog bench` for every back end, for the single "
        "valve or a scene; not combinable with explicit solver flags (see docs/accuracy.md)",
    )
    sim.set_defaults(func=cmd_simulate)

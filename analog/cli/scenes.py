"""``analog scenes``: the built-in scenes, listed; ``analog simulate SCENE`` runs one.

SCENE is a built-in name, a scene file (``.toml``) or a hand-written netlist (``.cir``/``.sp``)
made from the library's subcircuits; it dispatches here from ``analog simulate``. With a
scene, the model and solver flags of ``analog simulate`` (``--model``, ``--qin``, ``--reltol``,
...) are refused (exit 2): the scene holds its own circuit, duration and solver settings.
``--backend``, ``--out``, ``--json``, ``--timeout`` (isolated worker, time limit) and
``--preset`` (replaces the scene's solver settings) apply, exactly as for the single valve.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from analog.cli.commands import command_help


def register(sub) -> None:
    """Add ``analog scenes`` to the ``analog`` parser."""
    p = sub.add_parser("scenes", help=command_help("scenes"))
    p.add_argument("name", nargs="?", default=None, help="show this scene: description and netlist")
    p.add_argument(
        "--write-lib",
        action="store_true",
        help="regenerate netlists/elements.lib (the element subcircuits) and netlists/scenes/*.cir",
    )
    p.add_argument(
        "--everything",
        action="store_true",
        help="with NAME: show the netlist with every effect switched on (for comparison)",
    )
    p.add_argument(
        "--toml",
        action="store_true",
        help="with NAME: print the built-in scene's TOML file (a start for your own scene)",
    )
    p.set_defaults(func=cmd_scenes)


def cmd_scenes(args) -> int:
    """List the built-in scenes, show one, or regenerate the element library."""
    if args.write_lib:
        from analog.scenes.examples import write_library, write_scene_netlists

        print(f"wrote {write_library()}")
        for path in write_scene_netlists():
            print(f"wrote {path}")
        return 0
    if args.toml:
        from analog.model.params import ParameterError
        from analog.scenes.catalogue import builtin_scene_files

        files = builtin_scene_files()
        if args.name not in files:
            raise ParameterError(f"--toml: needs the name of a built-in scene ({', '.join(sorted(files))})")
        print(f"# {files[args.name]}")
        print(files[args.name].read_text(), end="")
        return 0
    if args.name:
        from analog.backends.spice.netlist import circuit_netlist
        from analog.scenes.scene import load_scene

        scene = load_scene(args.name)
        print(f"{scene.summary}\n  paper: {scene.paper}\n  effects: {', '.join(scene.effects) or 'none'}")
        print("\n".join("  " + ln for ln in scene.description.strip().splitlines()))
        print()
        print(
            circuit_netlist(
                scene.circuit, scene.duration_s, scene.settings_of("spice"), scene.saves, lean=not args.everything
            ),
            end="",
        )
        return 0
    from analog.scenes.catalogue import builtin_summaries  # the listing: the files' names and titles, no circuits

    for line in builtin_summaries():
        print(line)
    return 0


def load_target(target: str):
    """A Scene from a built-in name, a .toml file or a hand-written netlist.

    A netlist is a ``.cir``, ``.sp``, ``.net`` or ``.spice`` file; this is what ``analog simulate
    SCENE`` and ``analog analyze ... CIRCUIT`` take."""
    from analog.scenes.scene import load_scene

    path = Path(target)
    if path.suffix.lower() in (".cir", ".sp", ".net", ".spice"):
        from analog.scenes.reader import scene_from_netlist

        return scene_from_netlist(path)
    return load_scene(target)


def _fmt(value, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value, spec) if not isinstance(value, str) else value


def check_table(rows: list[dict]) -> str:
    """The check rows as an aligned text table."""
    cols = [
        ("backend", "s"),
        ("valve", "s"),
        ("t_from_s", "g"),
        ("t_to_s", "g"),
        ("expected", "s"),
        ("mode", "s"),
        ("check", "s"),
        ("period_s", ".4f"),
        ("dp_max_kpa", ".2f"),
        ("dp_min_kpa", ".2f"),
        ("dp_final_kpa", ".2f"),
        ("x_final_mm", ".3f"),
        ("wall_s", ".2f"),
    ]
    marks = {True: "ok", False: "FAILED", None: "-"}
    rows = [{**r, "check": marks[r.get("ok")]} for r in rows]
    cells = [[c for c, _ in cols]] + [[_fmt(r.get(c), f) for c, f in cols] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(cols))]
    return "\n".join("  ".join(row[i].rjust(widths[i]) for i in range(len(cols))) for row in cells)


def simulate_scene(args) -> int:
    """``analog simulate SCENE``: run a scene, print its checks, optionally write its files."""
    from analog.scenes.run import check_rows, run_scene, write_scene_run

    scene = load_target(args.scene)
    if args.out:  # refuse an unwritable or foreign folder before the run, not after it
        from analog.results.files import check_out_folder

        check_out_folder(args.out)
    from analog.cli.common import RunBar, backends_of

    backends = backends_of(args.backend)
    settings = None
    if args.preset:  # a measured preset replaces the scene's solver settings
        from analog.cli.common import preset_settings

        settings = preset_settings(args.preset, backends)
    results = {}
    for b in backends:  # one back end at a time, each with its bar (shown for a long run on a terminal)
        with RunBar(f"{scene.name} {b}") as bar:
            results.update(run_scene(scene, (b,), settings=settings, timeout_s=args.timeout, progress=bar.update))
    rows = check_rows(scene, results)
    if args.out:
        written = write_scene_run(Path(args.out), scene, results, rows)
    if args.json:
        from analog.results.files import to_json

        # the single valve's shape (docs/api.md), with the scene's name and its check windows
        print(
            to_json(
                {
                    "runs": [
                        {
                            "backend": b,
                            "status": r.status,
                            "message": r.message,
                            "wall_s": r.wall_s,
                            "steps": r.stats.get("steps"),
                            "stats": dict(r.stats),
                        }
                        for b, r in results.items()
                    ],
                    "scene": scene.name,
                    "checks": rows,
                }
            )
        )
    else:
        print(scene.summary)
        for b, r in results.items():
            steps = r.stats.get("steps")  # a run that timed out or crashed counted none
            print(f"  {b}: {r.status}, {r.wall_s:.2f} s" + ("" if steps is None else f", {steps} steps"))
            if not r.ok:
                print(f"{b}: {r.message}", file=sys.stderr)
        if rows:
            print(check_table(rows))
        if args.out:
            from analog.results.files import wrote_line

            print(wrote_line(written))
    failed_checks = [r for r in rows if r.get("ok") is False]
    for row in failed_checks:
        print(
            f"{row['backend']}: check failed for {row['valve']} over {row['t_from_s']:g}-{row['t_to_s']:g} s: expected "
            f"{row['expected']}, got {row['mode']}",
            file=sys.stderr,
        )
    runs_ok = all(r.ok for r in results.values())
    return 0 if runs_ok and not failed_checks else 1

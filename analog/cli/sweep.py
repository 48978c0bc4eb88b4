"""``analog sweep``: parameter sweeps on any concurrent.futures executor.

The base point takes the same flags as ``analog simulate`` (model, Q_in, damping, start,
duration, solver settings); each ``--grid NAME=...`` axis replaces one of them. Points run on
local processes (``--workers``) or on a Dask cluster (``--scheduler tcp://host:port``). With
``--out DIR`` the tidy table ``DIR/points.csv`` is written as points finish; running the same
command again continues where an interrupted sweep stopped.

Exit status: 0 when every point has a row (whatever its per-point status), 1 when points were
lost to a broken executor (run again to finish them), 2 for bad input, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from analog.cli.commands import command_help
from analog.model.params import ParameterError


def _axis(text: str):
    from analog.studies.sweep import parse_axis

    try:
        return parse_axis(text)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _whole(low: int):
    def parse(text: str) -> int:
        if not text.strip().isdigit() or int(text) < low:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {low}, got {text!r}")
        return int(text)

    return parse


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds > 0, got {text!r}")
    return value


def _folder(text: str) -> Path:
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    return path


def register(sub) -> None:
    """Add ``analog sweep`` to the ``analog`` parser."""
    from analog.backends import registry
    from analog.cli.common import add_model_args, preset_choices

    p = sub.add_parser(
        "sweep",
        help=command_help("sweep"),
        description=__doc__.split("\n\n")[1],
    )
    add_model_args(p)
    p.set_defaults(duration=None)  # None: 30 s for the single valve, the scene's own with --scene
    g = p.add_argument_group("sweep")
    g.add_argument(
        "--scene",
        default=None,
        metavar="SCENE",
        help="sweep a scene (built-in name or .toml) instead of the single valve; axes are "
        "VALVE__FIELD (e.g. valve__damping) and duration_s; the model flags do not apply",
    )
    g.add_argument(
        "--valve", default=None, help="with --scene: the valve whose metrics are tabled (default: the first)"
    )
    g.add_argument(
        "--grid",
        type=_axis,
        action="append",
        required=True,
        metavar="NAME=SPEC",
        help="an axis: NAME=v1,v2,... or NAME=START:STOP:N[:log]; NAME is a valve field "
        "(damping, rho, ...), q_in_slpm (alias qin), c0 or duration_s (repeatable)",
    )
    g.add_argument(
        "--backend",
        choices=registry.names(),
        default="spice",
        help="back end of every point (default spice); compiled runs chunks of points as one "
        "call on all cores, the fast path for mode maps",
    )
    g.add_argument(
        "--preset",
        choices=preset_choices(),
        default=None,
        help="measured solver presets (analog/backends/presets.py); replace the solver flags",
    )
    g.add_argument(
        "--out", type=_folder, default=None, help="folder of the resumable table (points.csv, sweep.json, modes.png)"
    )
    g.add_argument("--workers", type=_whole(1), default=None, help="local worker processes (default: CPUs)")
    g.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://127.0.0.1:8786 (default: local processes)",
    )
    g.add_argument(
        "--isolate",
        action="store_true",
        help="run each point in an isolated worker process (a crash or hang becomes a status)",
    )
    g.add_argument("--timeout", type=_seconds, default=None, help="per-point time limit, s (implies --isolate)")
    g.add_argument(
        "--chunk",
        type=_whole(1),
        default=None,
        help="points per task (default 1; 64 with --backend compiled, one compiled call on all cores)",
    )
    g.add_argument("--retry-failed", action="store_true", help="re-run points whose status is not ok")
    g.add_argument("--restart", action="store_true", help="discard what --out holds and start over")
    g.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal)",
    )
    g.add_argument("--plot", action="store_true", help="write DIR/modes.png (mode of each point; needs --out)")
    p.set_defaults(func=cmd_sweep)


def case_from_args(args):
    """The case of the base point: a SceneCase with --scene, else the SingleValveCase of the
    simulate-style flags."""
    from analog.cli.common import MODEL_FLAGS, SOLVER_FLAGS, refuse, solver_settings
    from analog.studies.sweep import SceneCase, SingleValveCase

    given: set[str] = getattr(args, "given", set())
    if args.scene is not None:
        refuse(
            given & (set(MODEL_FLAGS + SOLVER_FLAGS) - {"duration"}),
            "with --scene, which sets its own circuit and solver (--duration and --preset apply)",
        )
        settings = solver_settings(args, given, (args.backend,)) if args.preset else None
        return SceneCase(
            args.scene, duration_s=args.duration, backend=args.backend, valve=args.valve, settings=settings
        )
    if args.valve is not None:
        raise ParameterError("valve: --valve names a valve of a scene and needs --scene")

    overrides = {"damping": args.damping, **dict(args.set)}
    if args.rho is not None:
        overrides["rho"] = args.rho
    return SingleValveCase(
        model=args.model,
        overrides=tuple(overrides.items()),
        q_in_slpm=args.qin,
        c0=args.c0,
        start=args.start,
        dp0_kpa=args.dp0,
        x0_mm=args.x0,
        duration_s=30.0 if args.duration is None else args.duration,
        backend=args.backend,
        settings=solver_settings(args, given, (args.backend,)),
    )


def cmd_sweep(args) -> int:
    """Run the sweep; print the status counts and the throughput."""
    from analog.results.files import write_atomic
    from analog.studies.sweep import executor_for, run_sweep
    from analog.studies.sweep.store import FIGURE_NAME, TABLE_NAME

    if args.plot and args.out is None:
        raise ParameterError("plot: --plot writes DIR/modes.png and needs --out DIR")
    if args.restart and args.out is None:
        raise ParameterError("restart: --restart discards what --out DIR holds and needs --out DIR")
    grid = {}
    for name, values in args.grid:
        if name in grid:
            raise ParameterError(f"grid: axis {name!r} given twice")
        grid[name] = values
    case = case_from_args(args)
    from analog.backends.registry import backend

    if backend(args.backend).batches and args.scheduler is None and not (args.isolate or args.timeout):
        # the compiled batches use every core inside one call: run_sweep feeds them from one thread
        executor, close = None, (lambda: None)
    else:
        executor, close = executor_for(args.scheduler, args.workers)
    try:
        result = run_sweep(
            case,
            grid,
            out=args.out,
            executor=executor,
            isolate=args.isolate or args.timeout is not None,
            timeout_s=args.timeout,
            retry_failed=args.retry_failed,
            restart=args.restart,
            chunk_size=args.chunk,
            progress=args.progress,
        )
    finally:
        close()
    counts = ", ".join(f"{k} {v}" for k, v in sorted(result.status_counts().items()))
    print(
        f"{len(result.rows)} of {len(result.rows) + result.n_pending} points done"
        + (f" ({counts})" if counts else "")
        + f"; {result.n_run} run now in {result.wall_s:.2f} s "
        f"({result.runs_per_s:.2f} points/s), {result.n_resumed} found done"
    )
    if args.out is None:
        if not result.interrupted:
            print("no --out: the points' table is not kept (add --out DIR to keep it)", file=sys.stderr)
    else:
        print(f"table: {args.out / TABLE_NAME}")
        axes = [c for c in result.columns[1:] if c in case_axes(case)]
        if args.plot and result.rows:
            from analog.studies.sweep_plot import plot_mode_map

            x_axis, y_axis = (axes + axes)[:2] if len(axes) == 1 else axes[:2]
            what = (
                f"scene {args.scene}"
                if args.scene
                else f"{args.model} model, {args.start} start, {case.duration_s:g} s"
            )
            title = f"{what}, {args.backend}: mode over the last half"
            write_atomic(args.out / FIGURE_NAME, plot_mode_map(result.rows, x_axis, y_axis, title))
            print(f"figure: {args.out / FIGURE_NAME}")
    if result.interrupted:
        again = "run the same command again to continue" if args.out else "nothing is kept without --out DIR"
        print(f"analog: interrupted: {again}", file=sys.stderr)
        from analog.cli.common import end_if_compile_abandoned

        return end_if_compile_abandoned(130)
    if result.n_pending:
        print(
            f"{result.n_pending} points were lost to the executor: "
            + ("run the same command again to finish them" if args.out else "nothing is kept without --out DIR"),
            file=sys.stderr,
        )
        return 1
    return 0


def case_axes(case) -> set[str]:
    """The sweepable names of a case."""
    return set(case.axes())

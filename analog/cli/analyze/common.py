"""What the valve analyses of ``analog analyze`` share: their flags, the system they analyse,
the flow settings of their integrations, and how they print and write their results."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from analog.cli.common import ANALYSIS_OUTPUTS, number, system_from
from analog.model.params import ParameterError


def dumps(payload: dict) -> str:
    """``payload`` as the JSON text the analyses print and write."""
    from analog.results.files import to_json

    return to_json(payload)


def analysis_system(args):
    """The ValveSystem of the model flags; ``--duration`` and ``--confirm-backend`` without
    ``--confirm`` are refused (only its transients use them), not silently ignored. The solver
    and start flags are not on the analyses' parsers at all (they integrate with
    ``--cycle-rtol`` from their own starts)."""
    from analog.cli.common import refuse

    unused = set() if getattr(args, "confirm", False) else {"duration", "confirm_backend"}
    refuse(getattr(args, "given", set()) & unused, "without --confirm (they set its transients)")
    system = system_from(args)
    if args.psi is not None:
        from analog.model.params import ValveSystem

        system = ValveSystem(system.valve.with_overrides(psi_per_mm=args.psi), system.q_in_slpm, system.c0)
    return system


def emit(args, payload: dict, text: str, figure=None, name: str = "analysis") -> int:
    """Print JSON or text; with --out write <name>.json and, if given, <name>.png."""
    assert name in ANALYSIS_OUTPUTS, name  # the names check_figures_out lets into a folder
    if args.out:
        from analog.results.files import write_atomic

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / f"{name}.json", dumps(payload) + "\n")
        if figure is not None:
            from analog.results.plots import to_png

            write_atomic(out / f"{name}.png", to_png(figure()))
    print(dumps(payload) if args.json else text)
    return 0


def flow_settings(args):
    """The FlowSettings of the cycle integrations: ``--cycle-rtol`` as rtol and atol."""
    from analog.analysis.trajectory import FlowSettings

    return FlowSettings(rtol=args.cycle_rtol, atol=args.cycle_rtol)


def fmt(v, spec: str) -> str:
    """``v`` formatted with ``spec``, or ``-`` where it has no (finite) value."""
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def worst(checks: list[dict], key: str) -> str:
    """The largest ``key`` among the confirmation checks that have it, as ``%.2e`` (or ``-`` where none has it)."""
    return fmt(max((c[key] for c in checks if key in c), default=None), ".2e")


def confirm_header(args, checks: list[dict], what: str) -> str:
    """The first words of a confirmation line: by which back end, how long, how many agree."""
    return (
        f"confirmed by {args.confirm_backend} transients ({args.duration:g} s, metrics over the last half): "
        f"{sum(c['agrees'] for c in checks)} of {len(checks)} {what} agree on the modes"
    )


def inflows(args):
    """The inflow grid of ``--qmin/--qmax/--n`` (SLPM), checked; ``--qin`` is refused (the grid
    sets the inflow), not silently ignored."""
    import numpy as np

    from analog.cli.common import refuse

    refuse(getattr(args, "given", set()) & {"qin"}, "to an analysis over inflows (it takes --qmin, --qmax, --n)")

    if not args.qmax > args.qmin or args.qmin < 0:
        raise ParameterError(f"qmin/qmax: need 0 <= --qmin < --qmax, got {args.qmin:g} and {args.qmax:g}")
    if args.n < 2:
        raise ParameterError(f"n: the number of inflows must be >= 2, got {args.n}")
    return np.linspace(args.qmin, args.qmax, args.n)


def add_analysis_args(p: argparse.ArgumentParser) -> None:
    """The flags every valve analysis takes: the valve, ``--psi``, ``--json``, ``--out`` and
    ``--cycle-rtol``."""
    # the valve and --duration (the length of --confirm's or a CIRCUIT's transients) only: the
    # analyses integrate with their own settings (--cycle-rtol) from their own starts, so the
    # solver and start flags are not offered (and argparse refuses them in one line)
    from analog.cli.common import add_valve_args

    add_valve_args(p)
    p.add_argument("--psi", type=number, default=None, help="psi, 1/mm (same as --set psi_per_mm=...)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--out", default=None, help="folder for <analysis>.json and <analysis>.png")
    p.add_argument(
        "--cycle-rtol", type=number, default=1e-9, help="rtol = atol of the cycle integrations (default 1e-9)"
    )

"""Flag groups and helpers shared by the sub-commands (public: each sub-command module uses
them; none reaches into another's private names)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Set
from pathlib import Path

from analog.backends.settings import (
    COMPILED_METHODS,
    SCIPY_METHODS,
    SPICE_METHODS,
    CompiledSettings,
    ScipySettings,
    SpiceSettings,
)
from analog.model.params import ParameterError, ValveSystem, preset


def number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def ranged(rule: str, ok):
    """An argparse type: a finite number that satisfies ``ok`` (described by ``rule``), so a
    flag is checked where it enters, even by commands that do not use it."""

    def parse(text: str) -> float:
        value = number(text)
        if not ok(value):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}")
        return value

    return parse


positive = ranged("> 0", lambda v: v > 0)
nonneg = ranged(">= 0", lambda v: v >= 0)
unit_interval = ranged("in 0..1", lambda v: 0 <= v <= 1)
tolerance = ranged("> 0 and < 1", lambda v: 0 < v < 1)


def whole_positive(text: str) -> int:
    """argparse type: a whole number >= 1 (``1e6`` is accepted when it is whole)."""
    value = number(text)
    if value < 1 or value != int(value):
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(value)


def out_folder(text: str) -> str:
    """An output folder: a path that is a folder or does not exist yet (never a file, which
    writing into would destroy or fail on half way)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a folder name, got ''")
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    return text


#: what ``analog analyze ...`` writes with ``--out DIR``: <name>.json and, for most, <name>.png
ANALYSIS_OUTPUTS = (
    "equilibria",
    "stability",
    "cycles",
    "continuation",
    "cycle",
    "bifurcation",
    "bifurcation2",
    "modes",
    "inflow",
    "sensitivity",
    "fit",
    "basins",
)


def check_figures_out(out: str | None) -> None:
    """The ``--out DIR`` of ``analog figures`` and of every ``analog analyze``, checked before
    any work: new, or holding only files these commands write (the analyses' <name>.json and
    <name>.png and the paper's fig<name>.png: one folder may collect a study's figures, as
    docs/analysis.md does), and writable. ParameterError naming the folder otherwise, so no
    result is computed only to be lost, and no user file is mixed in with them."""
    if out is None:
        return
    from analog.results.files import check_out_folder
    from analog.studies.figures import FIGURES

    own = [f"{a}.{ext}" for a in ANALYSIS_OUTPUTS for ext in ("json", "png")] + [f"fig{f}.png" for f in FIGURES]
    check_out_folder(out, own=own, kind="figure and analysis", written_in_place=True)


def assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name.strip(), number(value)


def add_model_args(p: argparse.ArgumentParser) -> None:
    """The single valve's flags: its parameters, its run (duration, start) and every solver's
    settings (what ``simulate`` and ``sweep`` take)."""
    add_valve_args(p)
    add_run_args(p)
    add_solver_args(p)


def add_valve_args(p: argparse.ArgumentParser, duration: bool = True, title: str = "model") -> argparse._ArgumentGroup:
    """The valve's parameters (preset, Q_in, damping, rho, C0, --set) in a group named ``title``
    and, with ``duration``, ``--duration``: what an analysis of the valve takes (it integrates
    with its own settings)."""
    g = p.add_argument_group(title)
    g.add_argument(
        "--model",
        choices=("initial", "modified"),
        default="initial",
        help="parameter preset: Table 1 (initial) or Table 2 (modified) (default initial)",
    )
    g.add_argument("--qin", type=nonneg, default=4.0, help="inflow Q_in, SLPM (default 4)")
    g.add_argument("--damping", type=positive, default=20.0, help="dome damping b, N s/mm (default 20)")
    g.add_argument(
        "--rho", type=unit_interval, default=None, help="Eq. 37 minimum-opening factor, 0..1 (default: the preset's, 0)"
    )
    g.add_argument("--c0", type=positive, default=0.06, help="chamber capacitance C0, SLPM*s/kPa (default 0.06)")
    g.add_argument(
        "--set",
        type=assignment,
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override any valve parameter, e.g. --set psi_per_mm=5 (repeatable)",
    )
    if duration:
        g.add_argument("--duration", type=positive, default=30.0, help="simulated time, s (default 30)")
    return g


def add_run_args(p: argparse.ArgumentParser) -> None:
    """Where a transient of the single valve starts (``--start``, ``--dp0``, ``--x0``)."""
    g = p.add_argument_group("start")
    g.add_argument(
        "--start",
        choices=("closed", "equilibrium"),
        default="closed",
        help="closed: dp=0, x=-h0; equilibrium: beside the stable open equilibrium (default closed)",
    )
    g.add_argument("--dp0", type=number, default=None, help="initial Delta p, kPa (overrides --start)")
    g.add_argument("--x0", type=number, default=None, help="initial dome position, mm (overrides --start)")


def add_solver_args(p: argparse.ArgumentParser) -> None:
    """The settings of the three back ends (ngspice, scipy, compiled)."""
    add_spice_args(p)
    _add_ode_args(p)


def add_spice_args(p: argparse.ArgumentParser) -> None:
    """ngspice's settings (method, RELTOL, TSTEP, TMAX): all that a netlist holds of the solver."""
    s = p.add_argument_group("ngspice")
    s.add_argument(
        "--spice-method", choices=SPICE_METHODS, default="gear", help="ngspice integration method (default gear)"
    )
    s.add_argument(
        "--reltol",
        type=tolerance,
        default=SpiceSettings.reltol,
        help=f"ngspice RELTOL (default {SpiceSettings.reltol:g})",
    )
    s.add_argument(
        "--tstep",
        type=positive,
        default=SpiceSettings.tstep_s,
        help=f"ngspice TSTEP (output grid and first step), s (default {SpiceSettings.tstep_s:g})",
    )
    s.add_argument(
        "--tmax",
        type=positive,
        default=SpiceSettings.tmax_s,
        help=f"ngspice TMAX (largest internal step), s (default {SpiceSettings.tmax_s:g})",
    )


def _add_ode_args(p: argparse.ArgumentParser) -> None:
    """scipy's and the compiled back end's settings."""
    q = p.add_argument_group("scipy")
    q.add_argument(
        "--scipy-method",
        choices=SCIPY_METHODS,
        default=ScipySettings.method,
        help=f"solve_ivp method (default {ScipySettings.method}, with the analytic Jacobian)",
    )
    q.add_argument(
        "--rtol",
        type=tolerance,
        default=ScipySettings.rtol,
        help="relative tolerance of scipy and of the compiled back end (default 1e-8)",
    )
    q.add_argument(
        "--atol",
        type=positive,
        default=ScipySettings.atol,
        help="absolute tolerance, kPa and mm, of scipy and of the compiled back end (default 1e-10)",
    )
    q.add_argument(
        "--max-steps",
        type=whole_positive,
        default=None,
        metavar="N",
        help=f"bound on the steps of one scipy or compiled run (default {ScipySettings.max_steps:.0e} "
        f"for scipy, {CompiledSettings.max_steps:.0e} compiled); a run that needs more ends "
        "as failed, saying where it stopped",
    )
    c = p.add_argument_group("compiled")
    c.add_argument(
        "--compiled-method",
        choices=COMPILED_METHODS,
        default=CompiledSettings.method,
        help="compiled integrator: dopri5, rosenbrock23, rodas4 or auto (dopri5, switching to rodas4 "
        f"when the circuit is stiff; default {CompiledSettings.method})",
    )


def system_from(args) -> ValveSystem:
    """The ValveSystem of the model flags; a field given twice (``--damping 50 --set damping=5``,
    ``--rho`` and ``--set rho=...``) is refused rather than one of them silently winning."""
    given: set[str] = getattr(args, "given", set())
    sets = dict(args.set)
    for flag, fld in (("damping", "damping"), ("rho", "rho")):
        if flag in given and fld in sets:
            raise ParameterError(f"--{flag} and --set {fld}=...: the same parameter twice; give one of them")
    overrides = {"damping": args.damping, **sets}
    if args.rho is not None:
        overrides["rho"] = args.rho
    return ValveSystem(preset(args.model, **overrides), args.qin, args.c0)


def spice_settings(args) -> SpiceSettings:
    return SpiceSettings(reltol=args.reltol, method=args.spice_method, tstep_s=args.tstep, tmax_s=args.tmax)


def scipy_settings(args) -> ScipySettings:
    extra = {} if args.max_steps is None else {"max_steps": args.max_steps}
    return ScipySettings(method=args.scipy_method, rtol=args.rtol, atol=args.atol, **extra)


def summary_row(result, metrics) -> dict:
    """The JSON summary of one back end's run."""
    from analog.results.files import json_safe

    row = {"backend": result.backend, "status": result.status, "message": result.message}
    row.update(metrics.as_dict())
    row["wall_s"] = result.wall_s
    row["steps"] = result.stats.get("steps")
    row["stats"] = dict(result.stats)
    return json_safe(row)


def table(rows: list[dict]) -> str:
    cols = [
        ("backend", "{}"),
        ("status", "{}"),
        ("mode", "{}"),
        ("period_s", "{:.4f}"),
        ("dp_max_kpa", "{:.3f}"),
        ("dp_min_kpa", "{:.3f}"),
        ("x_final_mm", "{:.3f}"),
        ("wall_s", "{:.3f}"),
        ("steps", "{}"),
    ]
    cells = [[name for name, _ in cols]]
    for r in rows:
        cells.append(["-" if r.get(n) is None else f.format(r[n]) for n, f in cols])
    widths = [max(len(c[i]) for c in cells) for i in range(len(cols))]
    return "\n".join("  ".join(c[i].rjust(widths[i]) for i in range(len(cols))) for c in cells)


#: dests of the flags that describe the single valve and its start (not a scene's)
MODEL_FLAGS = ("model", "qin", "damping", "rho", "c0", "set", "duration", "start", "dp0", "x0")
#: dests of the explicit solver flags (replaced by --preset)
SOLVER_FLAGS = (
    "spice_method",
    "reltol",
    "tstep",
    "tmax",
    "scipy_method",
    "rtol",
    "atol",
    "compiled_method",
    "max_steps",
)


def refuse(flags: Set[str], allowed_with: str) -> None:
    """ParameterError naming ``flags`` (dests) that do not apply ``allowed_with`` (a phrase)."""
    if flags:
        names = ", ".join("--" + f.replace("_", "-") for f in sorted(flags))
        raise ParameterError(f"{names}: not applicable {allowed_with}")


def compiled_settings(args) -> CompiledSettings:
    """The compiled back end's settings: ``--rtol``/``--atol`` as for scipy, ``--compiled-method``."""
    extra = {} if args.max_steps is None else {"max_steps": args.max_steps}
    return CompiledSettings(rtol=args.rtol, atol=args.atol, method=args.compiled_method, **extra)


def solver_settings(args, given: set[str], backends: tuple[str, ...]) -> dict:
    """Back end -> its settings, of the solver flags or of ``--preset`` (which then must not be
    combined with explicit solver flags: refused rather than silently overridden; nor run a
    back end it has no settings for)."""
    if args.preset:
        return preset_settings(args.preset, backends, given)
    return {"spice": spice_settings(args), "scipy": scipy_settings(args), "compiled": compiled_settings(args)}


def preset_settings(name: str, backends: tuple[str, ...], given: Set[str] = frozenset()) -> dict:
    """Back end -> its settings in preset ``name`` for a run of ``backends``; ParameterError when
    explicit solver flags come with it or it has no settings for one of the back ends."""
    refuse(given & set(SOLVER_FLAGS), "with --preset (the preset sets the solver; give one or the other)")
    from analog.backends.presets import solver_preset

    return solver_preset(name).settings_for(backends)


def backends_of(choice: str) -> tuple[str, ...]:
    """The back ends of ``--backend``: one name, ``both`` (spice, scipy) or ``all`` (every one)."""
    from analog.backends.registry import group

    return group(choice)


def backend_choices() -> tuple[str, ...]:
    """The choices of ``--backend`` wherever a command runs one or several back ends: every
    registered back end, ``both`` and ``all`` (``backends.registry``)."""
    from analog.backends.registry import choices

    return choices()


def preset_choices() -> tuple[str, ...]:
    """The names ``--preset`` takes (``backends.presets``)."""
    from analog.backends.presets import STATED_ERRORS

    return tuple(STATED_ERRORS)


class RunBar:
    """A progress bar on stderr for one long run, shown when stderr is a terminal (``show``
    None) or ``show`` is True, once the run has taken more than ``DELAY_S`` (short runs print
    nothing); ``update`` takes the fraction of the run done (0 to 1): of the simulated time, as
    ``backends.simulate``'s ``progress`` reports it, or of the cells of a basin map."""

    DELAY_S = 1.0

    def __init__(self, label: str, show: bool | None = None):
        import sys

        # no terminal, no bar, and no tqdm imported (it imports importlib.metadata: 50-70 ms of a
        # piped run's start-up)
        self._bar = None
        if sys.stderr.isatty() if show is None else show:
            from tqdm import tqdm

            self._bar = tqdm(
                total=1000,
                desc=label,
                file=sys.stderr,
                delay=self.DELAY_S,
                leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
            )

    def update(self, fraction: float) -> None:
        """Move the bar to ``fraction`` (0 to 1) of the run."""
        if self._bar is None:
            return
        n = int(round(1000 * min(1.0, max(0.0, fraction))))
        if n > self._bar.n:
            self._bar.update(n - self._bar.n)

    def __enter__(self) -> RunBar:
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()


def end_if_compile_abandoned(status: int) -> int:
    """``status``, or the process ended at once with it when a Ctrl-C left numba compiling on
    the compiled back end's daemon thread (``compile_abandoned``): Python's own shutdown would
    wait seconds on numba's locks, and nothing is left to write (run folders are written whole
    or not at all, a sweep's table is closed line by line)."""
    import os
    import sys

    compiled = sys.modules.get("analog.backends.compiled.interrupt")  # never imported just for this
    if compiled is not None and compiled.compile_abandoned():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status

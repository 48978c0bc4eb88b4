"""``analog analyze``: phase-plane analysis from the command line, one module per analysis.

``analog analyze equilibria|stability|cycles|bifurcation|modes|inflow|sensitivity|fit`` take the model flags of
``analog simulate`` (plus ``--psi``), print a table or, with ``--json``, one JSON object, and
with ``--out DIR`` also write that JSON and a figure into DIR. ``equilibria`` and ``stability``
also take a CIRCUIT (scene, .toml or .cir): its steady states (``circuit_analysis.py``). What they
share (flags, the analysed system, printing and writing) is in ``common.py``.
"""

from __future__ import annotations

import functools

from analog.cli.analyze import bifurcation, cycles, equilibria, fit, inflow, modes, sensitivity, stability
from analog.cli.commands import command_help
from analog.cli.common import check_figures_out


def register(sub) -> None:
    """Add ``analyze`` (with its eight analyses) to the ``analog`` parser."""
    ana = sub.add_parser("analyze", help=command_help("analyze"))
    what = ana.add_subparsers(dest="analysis", required=True)
    equilibria.register(what)
    stability.register(what)
    cycles.register(what)
    from analog.cli import continuation

    continuation.add_arguments(
        what.add_parser(
            "continuation",
            help="trace equilibria in a parameter (folds, Hopf points, boundaries) and, with --param2, "
            "the Hopf and fold curves in two (any circuit or the single valve)",
        )
    )
    from analog.cli import cycle

    cycle.register(what)  # ``analyze cycle CIRCUIT``: the periodic orbit of any circuit (cli/cycle.py)
    bifurcation.register(what)
    modes.register(what)
    inflow.register(what)
    sensitivity.register(what)
    fit.register(what)
    from analog.cli import basins

    basins.register(what)
    for sub_parser in what.choices.values():  # every analysis checks its --out before it computes
        sub_parser.set_defaults(func=_out_checked(sub_parser.get_default("func")))


def _out_checked(func):
    """``func`` after ``check_figures_out`` of the analysis's ``--out``: a folder that would be
    refused is refused before minutes of work, not after."""

    @functools.wraps(func)
    def run(args):
        check_figures_out(getattr(args, "out", None))
        return func(args)

    return run

"""The sub-commands of ``analog``: each one's name, its one-line help and the module that adds
its parser and runs it.

The table is kept apart from those modules so that ``analog --help`` (which lists every
sub-command) and the parsing of one command import no other command's module: their imports,
and the building of a few hundred arguments, were most of a listing's start-up.
"""

from __future__ import annotations

#: name -> (module, one-line help), in the order ``analog --help`` lists them
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": (
        "analog.cli.simulate",
        "run the single valve or a scene in ngspice, scipy and/or the compiled back end",
    ),
    "netlist": (
        "analog.cli.netlist",
        "print the single valve's netlist as simulate runs it (its model, start and ngspice flags; "
        "a scene's: analog scenes NAME)",
    ),
    "scenes": ("analog.cli.scenes", "list the built-in scenes (run one with `analog simulate NAME`)"),
    "elements": (
        "analog.cli.elements",
        "list the element kinds of circuits and scenes, with fields, units and defaults",
    ),
    "params": ("analog.cli.params", "list the valve parameters: the paper's symbols, units, both presets"),
    "analyze": (
        "analog.cli.analyze",
        "phase-plane analysis: equilibria, stability, cycles, bifurcations, modes, inflow, sensitivity, fit",
    ),
    "figures": ("analog.cli.figures", "regenerate the model figures of the paper as PNG files"),
    "sweep": ("analog.cli.sweep", "run a parameter grid (e.g. damping x Q_in) on local processes or Dask"),
    "bench": ("analog.cli.bench", "work-precision study: error against wall time, ngspice, scipy and compiled"),
    "gas-effects": (
        "analog.cli.gas",
        "run a scene with each compressible effect ([gas]) alone and all together; a markdown table of the changes",
    ),
}


def command_help(name: str) -> str:
    """The one-line help of sub-command ``name``, as ``analog --help`` lists it."""
    return COMMANDS[name][1]

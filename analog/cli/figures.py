"""``analog figures --out DIR``: regenerate the model figures of the paper as PNG files."""

from __future__ import annotations

from pathlib import Path

from analog.cli.commands import command_help
from analog.model.params import ParameterError


def register(sub) -> None:
    """Add ``figures`` to the ``analog`` parser."""
    fig = sub.add_parser("figures", help=command_help("figures"))
    fig.add_argument("--out", required=True, help="folder for the PNG files")
    fig.add_argument("--only", default=None, help="comma-separated figure names, e.g. 5,7,9")
    fig.set_defaults(func=cmd_figures)


def cmd_figures(args) -> int:
    """``analog figures``: write the paper's model figures (PNG) into ``--out``, or only those of ``--only``."""
    from analog.studies.figures import FIGURES, write_figures

    only = [s.strip() for s in args.only.split(",")] if args.only else None
    if only:
        unknown = sorted(set(only) - set(FIGURES))
        if unknown:
            raise ParameterError(f"only: unknown figure(s) {unknown}; known: {sorted(FIGURES)}")
    from analog.cli.common import check_figures_out

    check_figures_out(args.out)
    written = write_figures(Path(args.out), only)
    for path in written:
        print(f"wrote {path}")
    return 0

"""Command line: ``analog`` and its sub-commands, one module each.

User errors (bad flags, values out of range, no equilibrium to start from) exit with status 2
and a one-line message naming the field; a back end that fails exits with status 1.
"""

from __future__ import annotations

import argparse
import os
import sys


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``analog simulate: error: ...``, exit 2),
    not a screen of usage before it; ``--help`` still prints the whole usage."""

    def __init__(self, *args, **kwargs):
        # no abbreviations: "--qi 5" would slip past the checks of which flags were given
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _VersionAction(argparse.Action):
    """``--version``: the version is read when asked for, so that building the parser (every
    command's start) does not import ``importlib.metadata``."""

    def __call__(self, parser, namespace, values, option_string=None):
        from analog import __version__

        print(f"softvalve-analog {__version__}")  # on stdout, as argparse's own version action
        parser.exit(0)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``analog`` argument parser. Given the command line ``argv``, only the sub-command it
    names is built whole (its module imported, its arguments added); every other one is its name
    and one-line help, all that ``analog --help`` prints and that parsing ``argv`` reads. Without
    ``argv``, every sub-command whole."""
    parser = OneLineParser(
        prog="analog",
        description="softvalve-analog: soft hysteretic pneumatic valves as an "
        "ngspice analogue, cross-checked against a scipy reference ODE and a compiled back end",
    )
    parser.add_argument("--version", action=_VersionAction, nargs=0, help="show the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    # the sub-commands' modules are imported here, inside main's guard against Ctrl-C, not when
    # the console script imports this module (an interrupt there would be a traceback)
    from importlib import import_module

    from analog.cli.commands import COMMANDS

    # argparse reads the first token that is no option as the sub-command (the top level's options
    # take no value), so this is the one that parsing ``argv`` enters
    chosen = None if argv is None else next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in COMMANDS.items():
        if argv is None or name == chosen:
            import_module(module).register(sub)
        else:
            sub.add_parser(name, help=help_text)
    return parser


def _chosen_parser(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.ArgumentParser:
    """The innermost sub-command parser that ``argv`` selects (``analyze equilibria`` -> its own)."""
    while True:
        sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        if sub is None:
            return parser
        name = next((a for a in argv if a in sub.choices), None)
        if name is None:
            return parser
        parser, argv = sub.choices[name], argv[argv.index(name) + 1 :]


def given_flags(parser: argparse.ArgumentParser, argv: list[str]) -> set[str]:
    """The dests of the options that ``argv`` spells out (``--x`` or ``--x=...``) for this
    (sub-)parser, so a command can refuse flags that do not apply instead of ignoring them."""
    out = set()
    for action in parser._actions:  # argparse keeps no record of which flags were given
        for opt in action.option_strings:
            if any(a == opt or a.startswith(opt + "=") for a in argv):
                out.add(action.dest)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``analog`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # a Ctrl-C while the parser's imports load (seconds on a busy machine), or those its
    # arguments' types make (a sweep's --grid imports numpy), is one line too
    try:
        from analog.model.params import ParameterError

        parser = build_parser(argv)
        args, extras = parser.parse_known_args(argv)
        chosen = _chosen_parser(parser, argv)
        if extras:  # said by the sub-command's parser, whose --help lists what it takes
            chosen.error(f"unrecognized arguments: {' '.join(extras)}")
        args.given = given_flags(chosen, argv)
    except KeyboardInterrupt:
        print("analog: interrupted", file=sys.stderr)
        return 130
    try:
        if getattr(args, "out", None):  # every command: a destination it cannot write is refused first
            from analog.results.files import check_writable

            check_writable(args.out)
        return args.func(args)
    except ParameterError as exc:
        print(f"analog: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line, no traceback; run folders are written whole or not at all
        print("analog: interrupted", file=sys.stderr)
        from analog.cli.common import end_if_compile_abandoned

        return end_if_compile_abandoned(130)
    except BrokenPipeError:  # the reader went away (``analog scenes | head``): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())

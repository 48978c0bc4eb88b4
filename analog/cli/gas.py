"""``analog gas-effects``: how much each compressible effect changes one scene (a table).

Runs the scene (default ``gas-supply``) with its [gas] table set to each effect alone and all
together (``studies/gas_effects``) and prints a markdown table; ``--out FILE.md`` writes it too.
"""

from __future__ import annotations

from analog.cli.commands import command_help


def register(sub) -> None:
    """Add ``analog gas-effects`` to the ``analog`` parser."""
    from analog.backends.registry import names
    from analog.studies.gas_defaults import DEFAULT_SCENE  # not the study: a parser loads no numpy

    p = sub.add_parser("gas-effects", help=command_help("gas-effects"))
    p.add_argument(
        "scene",
        nargs="?",
        default=DEFAULT_SCENE,
        help="a built-in scene or a scene .toml with orifices or chambers given by volume_ml; the "
        f"effects that reach none of its elements are left out (default {DEFAULT_SCENE})",
    )
    p.add_argument("--backend", choices=names(), default="scipy", help="back end to run (default scipy)")
    # dest out_file: the CLI's check of --out is for folders; this one is a file (checked below)
    p.add_argument(
        "--out",
        dest="out_file",
        default=None,
        metavar="FILE",
        help="also write the table to this markdown file (rewritten if it exists)",
    )
    p.set_defaults(func=cmd_gas_effects)


def cmd_gas_effects(args) -> int:
    """Print (and with --out write) the table."""
    from analog.model.params import ParameterError
    from analog.results.files import check_writable_file, write_atomic
    from analog.studies.gas_effects import gas_effect_rows, gas_effects_markdown

    out = check_writable_file(args.out_file) if args.out_file else None  # before the runs
    rows = gas_effect_rows(args.scene, args.backend)
    command = f"analog gas-effects {args.scene} --backend {args.backend}"
    text = gas_effects_markdown(rows, args.scene, args.backend, command)
    print(text, end="")
    if out is not None:
        try:
            write_atomic(out, text)
        except OSError as exc:
            raise ParameterError(f"out: cannot write {out} ({exc.strerror or exc})") from None
    return 0

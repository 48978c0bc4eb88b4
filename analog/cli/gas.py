"""``analog gas-effects``: how much each compressible effect changes one scene (a table).

Runs the scene (default ``gas-supply``) with its [gas] table set to each effect alone and all
together (``studies/gas_effects``) and prints a markdown table; ``--out FILE.md`` writes it too.
"""

from __future__ import annotations

BACKENDS = ("scipy", "compiled", "spice")


def register(sub) -> None:
    """Add ``analog gas-effects`` to the ``analog`` parser."""
    from analog.studies.gas_effects import DEFAULT_SCENE
    p = sub.add_parser("gas-effects", help="run a scene with each compressible effect ([gas]) alone and all "
                       "together; a markdown table of the changes")
    p.add_argument("scene", nargs="?", default=DEFAULT_SCENE,
                   help=f"a built-in scene or a scene .toml with orifices or chambers (default {DEFAULT_SCENE})")
    p.add_argument("--backend", choices=BACKENDS, default="scipy", help="back end to run (default scipy)")
    p.add_argument("--out", default=None, help="also write the table to this markdown file")
    p.set_defaults(func=cmd_gas_effects)


def cmd_gas_effects(args) -> int:
    """Print (and with --out write) the table."""
    from pathlib import Path

    from analog.studies.gas_effects import gas_effect_rows, gas_effects_markdown
    rows = gas_effect_rows(args.scene, args.backend)
    command = f"analog gas-effects {args.scene} --backend {args.backend}"
    text = gas_effects_markdown(rows, args.scene, args.backend, command)
    print(text, end="")
    if args.out:
        Path(args.out).write_text(text)
    return 0

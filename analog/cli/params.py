"""``analog params``: the valve parameters with the paper's symbols, units and both presets."""

from __future__ import annotations

from dataclasses import fields

from analog.cli.commands import command_help


def cmd_params(args) -> int:
    """Print every ValveParams field: symbol, unit, Table 1 and Table 2 value, meaning."""
    from analog.model.params import PRESETS, ValveParams

    rows: list[tuple[str, ...]] = [("field", "symbol", "unit", "initial", "modified", "meaning")]
    for f in fields(ValveParams):
        sym, unit, meaning = ValveParams.DESCRIPTIONS[f.name]
        vals = [
            "-" if getattr(PRESETS[m], f.name) is None else f"{getattr(PRESETS[m], f.name):g}"
            for m in ("initial", "modified")
        ]
        rows.append((f.name, sym, unit, *vals, meaning))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    for r in rows:
        print("  ".join(r[i].ljust(widths[i]) for i in range(5)) + "  " + r[5])
    print("\nSet any of them with --set FIELD=VALUE (e.g. --set psi_per_mm=5) or in a scene's valve 'set' table.")
    return 0


def register(sub) -> None:
    """Add ``analog params`` to the ``analog`` parser."""
    p = sub.add_parser("params", help=command_help("params"))
    p.set_defaults(func=cmd_params)

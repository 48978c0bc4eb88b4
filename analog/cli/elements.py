"""``analog elements``: every element kind with its fields, units and defaults (the registry)."""

from __future__ import annotations

import json


def element_table() -> list[dict]:
    """One row per (kind, field): kind, field, unit, default ("required" when none), meaning."""
    from analog.circuit.elements import KINDS
    rows = []
    for kind, cls in sorted(KINDS.items()):
        for f in cls.FIELDS:
            rows.append({"kind": kind, "field": f.name, "unit": f.unit,
                         "default": "required" if f.required else f.default, "meaning": f.doc,
                         "summary": cls.SUMMARY, "nodes": list(cls.NODE_ROLES)})
    return rows


def cmd_elements(args) -> int:
    """Print the element kinds (a table, or JSON with --json)."""
    from analog.circuit.elements import KINDS
    rows = element_table()
    if args.kind is not None and args.kind not in KINDS:
        from analog.model.params import ParameterError
        raise ParameterError(f"kind: unknown element kind {args.kind!r}; known: {', '.join(sorted(KINDS))}")
    if args.kind is not None:
        rows = [r for r in rows if r["kind"] == args.kind]
    if args.json:
        print(json.dumps(rows, indent=2, default=str))
        return 0
    for kind in dict.fromkeys(r["kind"] for r in rows):
        mine = [r for r in rows if r["kind"] == kind]
        print(f"{kind}: {mine[0]['summary']} (nodes: {', '.join(mine[0]['nodes'])})")
        for r in mine:
            default = r["default"] if r["default"] == "required" else f"default {r['default']}"
            unit = f" [{r['unit']}]" if r["unit"] else ""
            print(f"  {r['field']}{unit}, {default}: {r['meaning']}")
    return 0


def register(sub) -> None:
    """Add ``analog elements`` to the ``analog`` parser."""
    p = sub.add_parser("elements", help="list the element kinds of circuits and scenes, with fields, units and defaults")
    p.add_argument("kind", nargs="?", default=None, help="show only this kind")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_elements)

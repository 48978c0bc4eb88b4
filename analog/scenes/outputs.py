"""The output lines of a hand-written netlist, ``.meas`` and ``.print``, read into checked parts
and written again for the netlist the circuit writes, so that this netlist (``--out``) prints in
``ngspice -b`` what the user's own file prints.

Nothing of the user's text is copied: each line is cut into words, numbers and vectors; the
words must be ngspice's own ``.meas`` keywords, numbers are re-formatted (``render.fmt``),
vectors are ``v(node)``, ``v(a,b)`` or ``v(X<valve>.dome)`` of the circuit (its node and element
names as the circuit writes them: a numeric node ``1`` is ``n1`` there), and ``par('...')``
holds only such vectors, numbers, ``+ - * /`` and parentheses. The line's structure (which
keyword follows which) is left to ngspice, which judges the rewritten line as it judges the
user's.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping

from analog.backends.spice.render import fmt
from analog.scenes.spice_numbers import NetlistError, number

#: ngspice's ``.meas`` keywords for a transient (manual, ".meas(ure)"): the measure kinds and
#: the words of their windows, triggers and targets
MEAS_WORDS = frozenset(
    {
        "max",
        "min",
        "pp",
        "avg",
        "rms",
        "integ",
        "integral",
        "min_at",
        "max_at",
        "find",
        "when",
        "at",
        "trig",
        "targ",
        "val",
        "td",
        "rise",
        "fall",
        "cross",
        "from",
        "to",
        "deriv",
        "derivative",
    }
)
#: keywords whose value is a count (or ``last``), not a time or a level
_COUNTS = frozenset({"rise", "fall", "cross"})
_MEAS_NAME = re.compile(r"[a-z_][a-z0-9_]*")
_ITEM = re.compile(r"\s*(?:(?P<par>par\(\s*'[^']*'\s*\))|(?P<vec>v\([^()]*\))|(?P<word>[^\s=()']+))(?P<eq>\s*=)?", re.I)
_PAR_TOKEN = re.compile(
    r"\s*(?:(?P<vec>v\([^()]*\))|(?P<num>(?:\d+\.?\d*|\.\d+)(?:e[+-]?\d+)?[a-z]*)"
    r"|(?P<op>[-+*/()]))",
    re.I,
)


def vector(text: str, node: Callable[[str], str], dome: Mapping[str, str], where: str) -> str:
    """``v(node)``, ``v(a,b)`` or ``v(X<valve>.dome)`` as the circuit's netlist names it; ``node``
    maps a node of the user's text to the circuit's node (NetlistError for one it lacks), ``dome``
    the X name of a valve (lower case) to its written instance name."""
    inner = text.strip()[2:-1].strip()
    parts = [p.strip() for p in inner.split(",")]
    if len(parts) == 1 and parts[0].lower().endswith(".dome"):
        inst = parts[0][: -len(".dome")].lower()
        if inst not in dome:
            raise NetlistError(
                f"{where}: {text}: {inst!r} is not a valve of the netlist (its dome is v(X<valve>.dome))"
            )
        return f"v({dome[inst]}.dome)"
    if len(parts) not in (1, 2) or not all(parts):
        raise NetlistError(f"{where}: {text} is not v(node), v(a,b) or v(X<valve>.dome)")
    return "v(" + ",".join(node(p) for p in parts) + ")"


def _par(text: str, node, dome, where: str) -> str:
    body = text[text.index("'") + 1 : text.rindex("'")]
    out, pos = [], 0
    while body[pos:].strip():
        m = _PAR_TOKEN.match(body, pos)
        if not m:
            raise NetlistError(
                f"{where}: par('{body}'): only v(...) vectors, numbers, + - * / and parentheses "
                f"are carried, not {body[pos:].strip()[:20]!r}"
            )
        if m.group("vec"):
            out.append(vector(m.group("vec"), node, dome, where))
        elif m.group("num"):
            out.append(fmt(number(m.group("num"), where)))
        else:
            out.append(m.group("op"))
        pos = m.end()
    return "par('" + "".join(out) + "')"


def _items(text: str, where: str) -> list[tuple[str, str, bool]]:
    """(kind, text, followed by '=') of each item of an output line."""
    out, pos = [], 0
    while text[pos:].strip():
        m = _ITEM.match(text, pos)
        if not m:
            raise NetlistError(f"{where}: cannot read {text[pos:].strip()[:30]!r}")
        kind = next(k for k in ("par", "vec", "word") if m.group(k))
        out.append((kind, m.group(kind), bool(m.group("eq"))))
        pos = m.end()
    return out


def meas_line(rest: str, node, dome, where: str) -> str:
    """``.meas tran <name> ...`` rewritten from ``rest`` (what follows ``.meas``)."""
    items = _items(rest, where)
    if len(items) < 3 or items[0][1].lower() != "tran":
        raise NetlistError(f"{where}: expected .meas tran <name> ...: only transient measures are carried")
    name = items[1][1].lower()
    if items[1][0] != "word" or not _MEAS_NAME.fullmatch(name):
        raise NetlistError(f"{where}: .meas name {items[1][1]!r} is not a name (letters, digits, underscores)")
    words = [".meas", "tran", name]
    expect_value = None
    for kind, text, eq in items[2:]:
        if expect_value is not None:  # the value after a keyword= or a vector=
            if kind != "word":
                raise NetlistError(f"{where}: {expect_value}= needs a number, got {text!r}")
            words[-1] += "=" + (
                "last" if text.lower() == "last" and expect_value in _COUNTS else fmt(number(text, where))
            )
            expect_value = None
        elif kind == "word":
            word = text.lower()
            if word not in MEAS_WORDS:
                raise NetlistError(
                    f"{where}: {text!r} is not a .meas keyword of a transient "
                    f"({', '.join(sorted(MEAS_WORDS))}); par() and param= expressions aside"
                )
            words.append(word)
        else:
            words.append(_par(text, node, dome, where) if kind == "par" else vector(text, node, dome, where))
        if eq:
            expect_value = words[-1].split("(")[0]
    if expect_value is not None:
        raise NetlistError(f"{where}: {expect_value}= has no value")
    return " ".join(words)


def print_line(rest: str, node, dome, where: str) -> tuple[str, list[str]]:
    """``.print tran v(...) ...`` rewritten from ``rest`` (what follows ``.print``), and its vectors."""
    items = _items(rest, where)
    if not items or items[0][1].lower() != "tran" or len(items) < 2:
        raise NetlistError(f"{where}: expected .print tran v(node) ...: only a transient's vectors are carried")
    vectors = []
    for kind, text, eq in items[1:]:
        if kind != "vec" or eq:
            raise NetlistError(f"{where}: .print: {text!r} is not v(node), v(a,b) or v(X<valve>.dome)")
        vectors.append(vector(text, node, dome, where))
    return " ".join([".print", "tran", *vectors]), vectors

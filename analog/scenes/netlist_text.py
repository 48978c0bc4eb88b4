"""The text layer of the netlist reader: a deck's logical lines (the title skipped, comments and
``;`` tails dropped, ``+`` continuations joined, an element's ``* analog element`` line kept), the
library's ``.subckt`` blocks checked word for word and taken out, and PySpice's ``key = value``
spacing joined. ``scenes.reader`` reads what is left."""

from __future__ import annotations

from analog.backends.spice.annotation import is_annotation
from analog.backends.spice.library import library_subcircuits
from analog.scenes.spice_numbers import NetlistError


def logical_lines(text: str) -> list[tuple[int, str]]:
    """The deck's logical lines as (first line number, text): see the module docstring."""
    lines: list[tuple[int, str]] = []
    for i, raw in enumerate(text.splitlines(), start=1):
        if i == 1:
            continue  # the title line, as ngspice reads it
        line = raw.split(";", 1)[0].rstrip()
        if line.strip() and is_annotation(line):  # a comment to ngspice, an element's fields to the reader
            lines.append((i, line.strip()))
            continue
        if not line.strip() or line.lstrip().startswith("*"):
            continue
        if line.lstrip().startswith("+"):
            if not lines:
                raise NetlistError(f"line {i}: continuation without a line to continue")
            n, prev = lines[-1]
            lines[-1] = (n, prev + " " + line.lstrip()[1:])
            continue
        lines.append((i, line.strip()))
    return lines


def normalised(line: str) -> str:
    """A line compared word for word: lower case, single spaces."""
    return " ".join(line.lower().split())


def without_library_blocks(lines: list[tuple[int, str]], source: str) -> list[tuple[int, str]]:
    """The logical lines without the ``.subckt`` ... ``.ends`` blocks, each of which must be a
    subcircuit of the library, word for word (so ngspice runs what the reader reads); else
    NetlistError naming its line."""
    out: list[tuple[int, str]] = []
    block: list[tuple[int, str]] = []
    for n, line in lines:
        head = line.split()[0].lower()
        if head == ".subckt" and block:  # nested definitions are not in the subset: a missing .ends
            raise NetlistError(
                f"{source} line {block[0][0]}: {' '.join(block[0][1].split()[:2])} has no .ends before "
                f"the "
                f".subckt of line {n}"
            )
        if head == ".subckt" or block:
            block.append((n, line))
            if head != ".ends":
                continue
            start, header = block[0][0], block[0][1].split()
            name = header[1].lower() if len(header) > 1 else ""
            library = library_subcircuits()
            if name not in library:
                raise NetlistError(
                    f"{source} line {start}: .subckt {name!r} is not a subcircuit of valve.lib / "
                    "elements.lib; only the library's may be written inline"
                )
            want = [normalised(ln) for _, ln in logical_lines("*\n" + library[name])]
            if [normalised(ln) for _, ln in block] != want:
                raise NetlistError(
                    f"{source} line {start}: .subckt {name} differs from the library's; write "
                    "it as the library has it (or .include the library) so that ngspice runs "
                    "what analog reads"
                )
            block = []
            continue
        if head == ".ends":
            raise NetlistError(f"{source} line {n}: .ends without .subckt")
        out.append((n, line))
    if block:
        raise NetlistError(f"{source} line {block[0][0]}: .subckt without .ends")
    return out


def joined_equals(tokens: list[str]) -> list[str]:
    """``key = value`` (PySpice's spacing) as ``key=value``."""
    out: list[str] = []
    for tok in tokens:
        if out and (tok.startswith("=") or out[-1].endswith("=")):
            out[-1] += tok
        else:
            out.append(tok)
    return out

"""Read a hand-written netlist back into a Circuit, so both back ends can run it.

The subset (anything else is refused with a message naming the line):

- the first line is the title (as in ngspice) and is ignored; ``*`` comments; ``+`` continuations;
- ``.include`` of ``valve.lib`` or ``elements.lib`` only, at a path ngspice finds from the
  netlist's folder (a path it would not find is refused, as ngspice would fail on it);
- ``.subckt`` blocks of the library written inline (as ``backends/spice/pyspice.to_pyspice``
  does), each exactly the library's text (comments and spacing aside); any other is refused;
- ``I<name> 0 <node> [DC] <value> | PWL(t1 v1 ...)``: a flow source into ``node`` (SLPM);
- ``V<name> <node> 0 [DC] <value> | PWL(...)``: a pressure source (kPa), or the control voltage
  of a pinch (``rctl``) or a valve's damping/push port when that is what its node feeds;
- ``C<name> <node> 0 <value> [ic=<kPa>]``: a chamber; ``R<name> <a> <b> <value>``: a tube;
- ``X<name> <nodes...> <subckt> [name=value ...]`` for the library's subcircuits: the valves of
  valve.lib (parameters as there; missing ones take the preset of the subcircuit, ``x0`` the
  dome start), their ``_bctl``/``_push`` variants and ``_vent`` forms (no outlet node: the
  outlet is the atmosphere), ``orifice`` (and its gas-law forms ``orifice_mean_density`` and
  ``orifice_choked``, parameter ``bcrit``), ``pinch_linear``,
  ``pinch_orifice`` and ``bellows`` of elements.lib;
- ``.options`` (reltol abstol vntol chgtol method maxord; ``temp``/``tnom``, which PySpice
  writes, read and ignored: no element of the subset depends on temperature; ``key = value``
  with spaces as PySpice writes it); an option the deck does not set is ngspice's own default
  (``presets.NGSPICE_DEFAULTS``), as in ``ngspice -b`` (``--preset`` replaces them all);
- one ``.tran tstep tstop [0 [tmax]] uic`` (``uic`` required: without it ngspice solves an
  operating point these circuits lack; a second ``.tran`` is refused: ngspice runs each);
- ``.ic v(node)=value ...``: where nodes start, by ngspice's rules (``_node_starts``);
- ``.meas tran ...`` and ``.print tran v(...) ...``: read into checked parts (``outputs``) and
  carried to the netlist the circuit writes, so that it prints in ``ngspice -b`` what the deck
  prints; ``.save`` is read and ignored (every node's pressure and every valve's state are
  saved); ``.end``.

An element of any kind written with its ``* analog element`` line (``backends/spice/annotation``:
the kinds the writer writes from their laws, as ``B`` lines, and a round orifice) is read from
that line's fields; the device lines after it that carry its name must be exactly what the
element writes in the circuit read, else they are refused naming the first line that differs.

Any other ``B`` line (a behavioural source: a current or voltage given by an expression, which
the reader does not take, as it takes numbers and names only) and an ``E`` line (a controlled
source, which has no fluidic element) are refused, each with its reason in one line; a second
device of one name is refused naming both lines, as ngspice stops on it.

Names become element names without their SPICE letter (``Xvalve`` -> ``valve``); numeric nodes
become ``n<digits>``. Values are plain numbers with the usual SPICE suffixes (p n u m k meg g t;
``m`` is milli as in SPICE; ``f``, femto, is refused: ``0.1F`` read as farad is the usual slip, and
so is a bare ``M``, milli in SPICE whatever its case, where ``1M`` is meant as mega: write ``m`` or ``meg``);
no expressions, no ``.param`` (outside the library's own blocks), no ``.control``. The back
ends never run the user's text: the Circuit writes its own netlist from the checked names and
numbers.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from analog.model.params import ParameterError
from analog.backends.settings import SpiceSettings
from analog.backends.spice.annotation import is_annotation, read_annotation
from analog.circuit.circuit import Circuit
from analog.model.checks import NAME_PATTERN
from analog.circuit.profiles import Profile
from analog.scenes.spice_numbers import NetlistError, number
from analog.scenes.netlist_tokens import Capacitor, element_name, node_name, source_value, subckt_params
from analog.scenes.netlist_instances import build_element, read_instance
from analog.scenes.netlist_text import joined_equals, logical_lines, normalised, without_library_blocks


LIBRARIES = ("valve.lib", "elements.lib")


@dataclass(frozen=True)
class Deck:
    """A hand-written netlist as read: the circuit, its duration (s), its ngspice settings (the
    deck's ``.options`` and ``.tran`` over ngspice's own defaults, ``presets.NGSPICE_DEFAULTS``)
    and its output lines (``.meas``, ``.print``) written for the circuit's netlist
    (``outputs``), in the deck's order."""

    circuit: Circuit
    duration_s: float
    spice: SpiceSettings
    outputs: tuple[str, ...] = ()


def _elements_line(kind: str, token: str) -> str:
    """Why a B or an E line is refused, in one line each."""
    if kind == "b":
        return (
            f"element {token!r} is not in the subset (I, V, C, R, X): a behavioural source (B) is a current "
            "or voltage given by an expression, and the reader takes numbers and names only, so that every back "
            "end runs the same law (the B lines analog writes follow their element's '* analog element' line "
            'and are read with it): write the law as a custom element in a scene file (kind = "custom", '
            "docs/scenes.md)"
        )
    return (
        f"element {token!r} is not in the subset (I, V, C, R, X): a voltage-controlled source (E) has no "
        "fluidic element in analog; the one analog writes, an actuator's copy of its pressure, holds the "
        "measured curve only as rendered polynomials, which cannot be read back: give the actuator in a "
        "scene file"
    )


@dataclass
class _Reading:
    """What ``read_deck`` has gathered from a deck's lines so far (one pass, in line order)."""

    source: str
    folder: Path | None
    used: set[str] = field(default_factory=set)  # element names given out
    devices: dict[str, int] = field(default_factory=dict)  # instance name (lower case) -> its line
    specs: list[tuple[str, dict]] = field(default_factory=list)  # (kind, fields) of each element
    # node -> (name, where, profile, token) of its V source
    vsources: dict[str, tuple[str, str, Profile, str]] = field(default_factory=dict)
    control_nodes: dict[str, tuple[str, str]] = field(default_factory=dict)  # node -> (element, role)
    caps: dict[str, list[Capacitor]] = field(default_factory=dict)  # node -> its capacitances
    options: dict = field(default_factory=dict)
    duration: float | None = None
    tran_line: int | None = None
    ended: bool = False
    ic_lines: dict[str, tuple[float, int]] = field(default_factory=dict)  # node -> (.ic value, line)
    output_lines: list[tuple[int, str, str]] = field(default_factory=list)  # (line, head, rest) of .meas / .print
    annotated: list[_Annotated] = field(default_factory=list)  # elements given by their annotation lines
    block: _Annotated | None = None  # the one whose lines are being read


@dataclass
class _Annotated:
    """An element given by its ``* analog element`` line (``backends/spice/annotation``): the
    line's number, the element's name and kind, and the device lines that follow it and carry
    its name (``<letter><name>`` or ``<letter><name>_...``), which must be what it writes."""

    n: int
    name: str
    kind: str
    lines: list[tuple[int, str]] = field(default_factory=list)

    def owns(self, token: str) -> bool:
        """True when the device ``token`` is one of this element's lines."""
        bare = token[1:].lower()
        return bare == self.name or bare.startswith(self.name + "_")


def read_deck(text: str, source: str = "netlist", folder: Path | None = None) -> Deck:
    """The Deck of a hand-written netlist; NetlistError names the offending line. ``folder``:
    where the netlist lives; an ``.include`` must then name a file that ngspice finds from there
    (relative paths are relative to the netlist)."""
    r = _Reading(source, folder)
    for n, line in without_library_blocks(logical_lines(text), source):
        where = f"{source} line {n}"
        if r.ended:
            raise NetlistError(f"{where}: text after .end")
        if is_annotation(line):
            _annotation(r, n, line, where)
        elif r.block is not None and not line.startswith(".") and r.block.owns(line.split()[0]):
            _claimed_line(r, n, line, where)
        else:
            r.block = None
            if line.startswith("."):
                _dot_line(r, n, line, where)
            else:
                _device_line(r, n, line.split(), where)
    return _deck(r)


def _annotation(r: _Reading, n: int, line: str, where: str) -> None:
    """An element from its ``* analog element`` line; the device lines after it that carry its
    name are its own (``_claimed_line``), checked against what it writes once the circuit is made."""
    try:
        kind, token, values = read_annotation(line, where)
    except ParameterError as exc:  # the line's own refusal, as the reader's error
        raise NetlistError(str(exc)) from None
    name = token.lower()
    if not NAME_PATTERN.fullmatch(name) or name in r.used:
        raise NetlistError(
            f"{where}: element name {token!r} is not usable (letters, digits, single underscores; one element per name)"
        )
    r.used.add(name)
    r.block = _Annotated(n, name, kind)
    r.annotated.append(r.block)
    r.specs.append((kind, {"name": name, **values}))


def _claimed_line(r: _Reading, n: int, line: str, where: str) -> None:
    """A device line of the annotated element being read: kept to be checked against what the
    element writes; a capacitor on a node of the circuit gives that node's start (``ic=``) like
    a chamber's would."""
    assert r.block is not None
    tokens = line.split()
    head = tokens[0].lower()
    if head in r.devices:  # ngspice stops on it: "device already exists"
        raise NetlistError(
            f"{where}: element name {tokens[0]} is used twice (first on line {r.devices[head]}); "
            "ngspice stops on a second device of one name"
        )
    r.devices[head] = n
    r.block.lines.append((n, line))
    if head[0] == "c" and len(tokens) >= 4 and "__" not in tokens[1]:
        extra = subckt_params(joined_equals(tokens[4:]), where)
        r.caps.setdefault(node_name(tokens[1], where), []).append(
            Capacitor(tokens[0], n, number(tokens[3], where), extra.get("ic"))
        )


def _dot_line(r: _Reading, n: int, line: str, where: str) -> None:
    """A control line (``.include``, ``.options``, ``.tran``, ``.ic``, outputs, ``.end``)."""
    tokens = line.split()
    head = tokens[0].lower()
    if head == ".include":
        _include(tokens, r.folder, where)
    elif head == ".options" or head == ".option":
        _options(tokens, r.options, where)
    elif head == ".tran":
        _tran(r, n, tokens, where)
    elif head in (".save", ".probe"):
        return  # the circuit saves every node's pressure and every valve's state anyway
    elif head in (".meas", ".measure", ".print"):
        r.output_lines.append(
            (n, ".print" if head == ".print" else ".meas", line.split(None, 1)[1] if len(tokens) > 1 else "")
        )
    elif head == ".ic":
        for tok in joined_equals(tokens[1:]):
            m = re.fullmatch(r"(?i)v\(([^()=]+)\)=(\S+)", tok)
            if not m:
                raise NetlistError(f"{where}: expected v(node)=value in .ic, got {tok!r}")
            r.ic_lines[node_name(m.group(1), where)] = (number(m.group(2), where), n)
    elif head == ".end":
        r.ended = True
    else:
        raise NetlistError(f"{where}: {tokens[0]} is not in the subset this reader understands")


def _include(tokens: list[str], folder: Path | None, where: str) -> None:
    if len(tokens) != 2 or Path(tokens[1].strip("'\"")).name not in LIBRARIES:
        raise NetlistError(f"{where}: only .include valve.lib / elements.lib is understood")
    target = Path(tokens[1].strip("'\""))
    if folder is not None and not (target if target.is_absolute() else folder / target).is_file():
        raise NetlistError(
            f"{where}: ngspice would not find {target} from {folder} (include paths are relative to the netlist)"
        )


def _options(tokens: list[str], options: dict, where: str) -> None:
    numeric = []
    for tok in joined_equals(tokens[1:]):
        if tok.lower().startswith(("temp=", "tnom=")):
            continue  # PySpice's defaults; nothing in the subset depends on temperature
        if tok.lower().startswith("method="):
            options["method"] = tok.split("=", 1)[1].lower()
        else:
            numeric.append(tok)
    for key, value in subckt_params(numeric, where).items():
        if key not in ("reltol", "abstol", "vntol", "chgtol", "maxord"):
            raise NetlistError(f"{where}: option {key!r} is not understood")
        options[key] = value


def _tran(r: _Reading, n: int, tokens: list[str], where: str) -> None:
    if r.tran_line is not None:  # ngspice runs each .tran in turn (tran1, tran2, ...)
        raise NetlistError(
            f"{where}: a second .tran (the first on line {r.tran_line}): ngspice runs "
            "every .tran in turn, analog runs one transient; keep one"
        )
    r.tran_line = n
    if "uic" not in (t.lower() for t in tokens[1:]):
        raise NetlistError(
            f"{where}: .tran without uic: ngspice would first solve an operating "
            "point, which a valve circuit does not have (a singular matrix); add uic"
        )
    args = [t for t in tokens[1:] if t.lower() != "uic"]
    if len(args) < 2 or len(args) > 4:
        raise NetlistError(f"{where}: expected .tran tstep tstop [0 [tmax]] [uic]")
    vals = [number(a, where) for a in args]
    if len(vals) > 2 and vals[2] != 0:
        raise NetlistError(f"{where}: tstart must be 0")
    r.options["tstep_s"], r.duration = vals[0], vals[1]
    if len(vals) == 4:
        r.options["tmax_s"] = vals[3]


def _device_line(r: _Reading, n: int, tokens: list[str], where: str) -> None:
    """A device line (I, V, C, R, X; E and B refused), its element put in ``r.specs`` (a V
    source in ``r.vsources``, sorted out at the end)."""
    head = tokens[0].lower()
    kind = head[0]
    if head in r.devices:  # ngspice stops on it: "device already exists"
        raise NetlistError(
            f"{where}: element name {tokens[0]} is used twice (first on line {r.devices[head]}); "
            "ngspice stops on a second device of one name"
        )
    r.devices[head] = n
    if kind == "i":
        if len(tokens) < 4 or node_name(tokens[1], where) != "atm":
            raise NetlistError(
                f"{where}: a flow source is I<name> 0 <node> <value>: flow from the atmosphere into node"
            )
        r.specs.append(
            (
                "flow_source",
                {
                    "name": element_name(tokens[0], r.used, where),
                    "node": node_name(tokens[2], where),
                    "q_slpm": source_value(tokens[3:], where),
                },
            )
        )
    elif kind == "v":
        if len(tokens) < 4 or node_name(tokens[2], where) != "atm":
            raise NetlistError(f"{where}: a pressure source is V<name> <node> 0 <value>")
        node = node_name(tokens[1], where)
        if node in r.vsources:
            raise NetlistError(f"{where}: node {node} already has a voltage source")
        r.vsources[node] = (tokens[0], where, source_value(tokens[3:], where), tokens[0])
    elif kind == "c":
        if len(tokens) < 4 or node_name(tokens[2], where) != "atm":
            raise NetlistError(f"{where}: a chamber is C<name> <node> 0 <value> [ic=<kPa>]")
        node = node_name(tokens[1], where)
        extra = subckt_params(joined_equals(tokens[4:]), where)
        if set(extra) - {"ic"}:
            raise NetlistError(f"{where}: only ic= is understood on a capacitor")
        c = number(tokens[3], where)
        r.caps.setdefault(node, []).append(Capacitor(tokens[0], n, c, extra.get("ic")))
        r.specs.append(("chamber", {"name": element_name(tokens[0], r.used, where), "node": node, "c": c}))
    elif kind == "r":
        if len(tokens) != 4:
            raise NetlistError(f"{where}: a tube is R<name> <a> <b> <value>")
        r.specs.append(
            (
                "tube",
                {
                    "name": element_name(tokens[0], r.used, where),
                    "a": node_name(tokens[1], where),
                    "b": node_name(tokens[2], where),
                    "r": number(tokens[3], where),
                },
            )
        )
    elif kind == "x":
        read_instance(tokens, n, where, r.used, r.specs, r.control_nodes, r.caps)
    elif kind in ("e", "b"):
        raise NetlistError(f"{where}: {_elements_line(kind, tokens[0])}")
    else:
        raise NetlistError(f"{where}: element {tokens[0]!r} is not in the subset (I, V, C, R, X)")


def _deck(r: _Reading) -> Deck:
    """The Deck of what the lines gave: voltage sources sorted into control inputs and pressure
    sources, node starts, the elements built and checked as a circuit."""
    source, specs = r.source, r.specs
    if r.duration is None:
        raise NetlistError(f"{source}: no .tran line: the duration is unknown")
    # voltage sources: control inputs where they feed a control port, pressure sources elsewhere
    controls = {}
    for node, (token, where, prof, _) in r.vsources.items():
        if node in r.control_nodes:
            controls[node] = prof
        else:
            specs.append(("pressure_source", {"name": element_name(token, r.used, where), "node": node, "p_kpa": prof}))
    reserved = sorted(
        n
        for _, spec in specs
        for k, n in spec.items()
        if k in ("node", "a", "b", "inlet", "outlet") and isinstance(n, str) and "__" in n
    )
    if reserved:
        raise NetlistError(f"{source}: node(s) {reserved}: names with '__' are reserved for control nodes")
    # an annotated element's inputs over time are nodes of its own V sources, not of the circuit
    inputs = {ln.split()[1].lower() for a in r.annotated for _, ln in a.lines if ln[0] in "vV"}
    starts = {k: v for k, v in r.ic_lines.items() if k not in r.control_nodes and k not in inputs}
    initial = _node_starts(r.caps, starts, source)
    missing = sorted(set(r.control_nodes) - set(controls))
    if missing:
        raise NetlistError(f"{source}: control node(s) {missing} have no V source to drive them")
    elements = [build_element(kind, spec, controls) for kind, spec in specs]
    from analog.backends.presets import NGSPICE_DEFAULTS

    options: dict[str, Any] = {k: (int(v) if k == "maxord" else v) for k, v in r.options.items()}
    settings = replace(NGSPICE_DEFAULTS, **options)
    circuit = Circuit(tuple(elements), initial, title="hand-written netlist")
    _check_annotated(r, circuit)
    return Deck(circuit, r.duration, settings, _outputs(r.output_lines, circuit, specs, source))


def _check_annotated(r: _Reading, circuit: Circuit) -> None:
    """Each annotated element's lines (and the ``.ic`` of its input nodes) must be what it
    writes in this circuit (``netlist.written``): else ngspice would run other laws than the
    element analog reads."""
    if not r.annotated:
        return
    from analog.backends.spice.netlist import context, written

    ctx = context(circuit)
    for a in r.annotated:
        out = written(circuit.element(a.name), ctx)
        want = [normalised(ln) for ln in out.lines if not ln.startswith("*")]
        got = [normalised(ln) for _, ln in a.lines]
        ics = {node: r.ic_lines.get(node, (None, None))[0] for node in out.ics}
        if got != want or ics != out.ics:
            first = next((n for (n, ln), w in zip(a.lines, want) if normalised(ln) != w), a.n)
            raise NetlistError(
                f"{r.source} line {first}: the lines of {a.kind} {a.name} differ from what its "
                f"'* analog element' line (line {a.n}) writes, so ngspice would run another "
                "element than analog reads: change its fields on that line and write the netlist "
                "again"
            )


def read_netlist(
    text: str, source: str = "netlist", folder: Path | None = None
) -> tuple[Circuit, float, SpiceSettings]:
    """(circuit, duration_s, ngspice settings) of a hand-written netlist (``read_deck``)."""
    deck = read_deck(text, source, folder)
    return deck.circuit, deck.duration_s, deck.spice


def _node_starts(
    caps: dict[str, list[Capacitor]], ic_lines: dict[str, tuple[float, int]], source: str
) -> dict[str, float]:
    """Each node's start (kPa), by ngspice's rules with ``uic`` (manual, ".ic"): a capacitor
    starts at its own ``ic=``, which "takes precedence over the .ic values", else at the node's
    ``.ic``, else at 0; a bellows starts at its ``p0`` (its start sits inside the subcircuit,
    which ``.ic`` does not reach: a ``.ic`` that differs from it is refused). Capacitors of one
    node with different starts equalise in ngspice's first step, each keeping its charge C*start
    (measured: 0.06 at 0 and 0.01 at 5 kPa start the node at 0.7143 kPa), so the node starts at
    sum(C*start)/sum(C); with a pressure-dependent bellows among them that is refused. A node
    without capacitance keeps its ``.ic`` (the circuit refuses such a node anyway)."""
    out = {node: value for node, (value, _) in ic_lines.items() if node not in caps}
    for node, parts in caps.items():
        ic, ic_n = ic_lines.get(node, (None, None))
        for p in parts:
            if p.bellows and ic is not None and ic != p.start:
                raise NetlistError(
                    f"{source} line {ic_n}: .ic v({node})={ic:g} does not reach the bellows "
                    f"{p.token}, which starts at its p0={p.start:g} in ngspice; write p0={ic:g} on "
                    f"its line (line {p.n})"
                )
        starts = [(p, p.start if p.start is not None else (ic if ic is not None else 0.0)) for p in parts]
        values = {s for _, s in starts}
        if len(values) == 1:
            out[node] = values.pop()
            continue
        nonlinear = [p for p in parts if p.c1 > 0]
        if nonlinear:
            listed = ", ".join(f"{p.token} at {s:g}" for p, s in starts)
            raise NetlistError(
                f"{source} line {nonlinear[0].n}: node {node}: {listed} kPa: the pressure-dependent "
                f"bellows {nonlinear[0].token} needs the node's one start; give them the same"
            )
        out[node] = sum(p.c * s for p, s in starts) / sum(p.c for p in parts)
    return out


def _outputs(
    lines: list[tuple[int, str, str]], circuit: Circuit, specs: list[tuple[str, dict]], source: str
) -> tuple[str, ...]:
    """The deck's ``.meas`` and ``.print`` lines for the circuit's netlist (``outputs``)."""
    from analog.backends.spice.netlist import spice_node
    from analog.scenes.outputs import meas_line, print_line

    nodes = circuit.nodes
    # a valve's dome in the user's text is v(<X name>.dome); the circuit writes x<element name>
    dome = {spec["token"]: f"x{spec['name']}" for kind, spec in specs if kind == "valve"}
    out = []
    for n, head, rest in lines:
        where = f"{source} line {n}"

        def node(text: str, where: str = where, head: str = head) -> str:
            name = node_name(text, where)
            if name not in nodes:
                raise NetlistError(f"{where}: {head}: node {text!r} is not a node of the netlist")
            return spice_node(name)

        out.append(meas_line(rest, node, dome, where) if head == ".meas" else print_line(rest, node, dome, where)[0])
    return tuple(out)


def scene_from_netlist(path: str | Path):
    """A Scene (no checks) from a hand-written netlist file, for ``analog simulate FILE.cir``:
    its circuit, duration, ngspice settings and output lines (``Deck``)."""
    from analog.scenes.scene import Scene

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f"netlist {path}: {exc.strerror}") from None
    deck = read_deck(text, path.name, path.resolve().parent)
    saves = tuple(deck.circuit.default_saves())
    return Scene(
        "netlist",
        "hand-written netlist",
        "",
        "",
        deck.circuit,
        deck.duration_s,
        (),
        (),
        saves,
        saves,
        {"spice": deck.spice},
        source=str(path),
        measures=deck.outputs,
    )

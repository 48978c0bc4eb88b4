"""What a compiled run needs, kept beside the compiled code, so that running a circuit again
imports neither sympy nor scipy.

The generated module of a circuit structure (``codegen``) is found through an index keyed by
the structure's sympy expressions; building them (and importing sympy) was most of a warm
run's start-up. This cache is keyed by a canonical text of the circuit itself, made without
sympy (``circuit_text``): every element's kind and every field of its dataclass (numbers
written exactly, profiles as their points), the initial pressures, and a digest of the code
that turns a circuit into its ODE and its kernel (``code_digest``). Its entry (JSON) holds the
generated module's name and the run's layout: state names and start, the valves' switches, the
constants and their labels, the input schedules, the start branch and the text of each trace's
numpy function.

A circuit that differs in any number is another entry (the layout holds the numbers): its first
run takes the sympy path and writes the entry, but finds its structure's compiled code through
the index, so it does not compile. An entry that is unreadable, written by other code, or names
a module that is gone is ignored and written anew. A compiled map of the single valve takes its
structure from its case's own valve, whatever the chunk (``studies/sweep/cases.py``), so every
chunk of every map of that case reads one entry; an entry read is kept for the rest of the
process (``load``).

Cache folder: ``$SOFTVALVE_CACHE_DIR``, else ``$XDG_CACHE_HOME/softvalve-analog/compiled``, else
``~/.cache/softvalve-analog/compiled``; entries in its ``runs`` folder.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import json
import numbers
import os
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np

from analog.backends.atomic import write_atomic
from analog.circuit.circuit import Circuit
from analog.circuit.profiles import Profile
from analog.backends.compiled.folder import cache_dir

#: generated module name -> the imported module (numba's cache finds functions by module name)
LOADED: dict[str, object] = {}
#: the generated modules whose source file this process wrote (``codegen.compiled_module``):
#: numba's cache holds nothing of them (its entries are stamped with their source file's time
#: and size), so their functions compile here, unless another process that wrote the same
#: source at the same moment compiles them first (``circuit_code._compile``). Here, not in
#: codegen, so that a run of a kept circuit, which needs no codegen, imports no sympy to read it
WRITTEN: set[str] = set()
#: the version of the entries' layout (part of every key)
LAYOUT_VERSION = 2
#: entries kept at most (each a few kB; a scene sweep on the compiled back end writes one a
#: point): beyond it the oldest quarter is removed
MAX_ENTRIES = 2000
#: the package folders whose code decides a circuit's ODE, its generated code or this layout
_CODE = ("circuit", "model", "backends/ode/assemble.py", "backends/compiled")
#: what a trace's text may use (the namespace sympy's lambdify gives its "numpy" functions)
_TRACE_IMPORTS = "import numpy; from numpy import *; from numpy.linalg import *"
#: (cache folder, circuit text) -> (module, CachedOde) of the entries read in this process
_READ: dict[tuple[str, str], tuple[object, CachedOde]] = {}
#: entries kept in ``_READ`` at most
MAX_READ = 256


def import_generated(name: str, path: Path):
    """Import the generated module ``name`` from ``path`` (once per process)."""
    if name in LOADED:
        return LOADED[name]
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None  # a .py path always has a source loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # numba's cache finds a module's functions by its name
    spec.loader.exec_module(module)
    LOADED[name] = module
    return module


# ------------------------------------------------------------------ the key
def canonical(value) -> str | None:
    """Exact text of a field's value; None for a value this cache does not key (a sympy law)."""
    if value is None or isinstance(value, (bool, str)):
        return json.dumps(value)
    if isinstance(value, numbers.Integral):
        return repr(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))  # shortest text that reads back as the same float
    if isinstance(value, Path):
        return json.dumps(str(value))
    if isinstance(value, Profile):
        return "Profile" + (canonical(value.points) or "")
    if isinstance(value, (tuple, list)):
        items = [canonical(v) for v in value]
        return None if None in items else "(" + ",".join(str(v) for v in items) + ")"
    if isinstance(value, dict):
        pairs = [(canonical(k), canonical(v)) for k, v in sorted(value.items())]
        return None if any(None in p for p in pairs) else "{" + ",".join(f"{k}:{v}" for k, v in pairs) + "}"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        named = [(f.name, canonical(getattr(value, f.name))) for f in dataclasses.fields(value)]
        if any(v is None for _, v in named):
            return None
        return type(value).__name__ + "(" + ",".join(f"{k}={v}" for k, v in named) + ")"
    return None


def circuit_text(circuit: Circuit) -> str | None:
    """A text equal for two circuits exactly when they are the same circuit (elements in order
    with every field, initial pressures); None when an element holds something it cannot write
    exactly (a custom law given as a sympy expression)."""
    lines = []
    for e in circuit.elements:
        text = canonical(e)
        if text is None:
            return None
        lines.append(f"{e.KIND} {text}")
    lines.append("initial " + (canonical(dict(circuit.initial_kpa)) or ""))
    return "\n".join(lines)


@lru_cache(maxsize=1)
def code_digest() -> str:
    """Digest of the code that decides a circuit's ODE, generated code and layout, and of the
    numba that compiles it: an entry written by other code is never read."""
    root = Path(__file__).resolve().parents[2]
    files = []
    for part in _CODE:
        path = root / part
        files += sorted(path.rglob("*.py")) if path.is_dir() else [path]
    h = hashlib.sha256(f"layout {LAYOUT_VERSION}\n".encode())
    for f in files:
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    for package in ("numba", "sympy"):  # the compiler, and the printer of the traces' text
        h.update(f"{package} {_version(package)}\n".encode())
    return h.hexdigest()


def _version(package: str) -> str:
    module = sys.modules.get(package)
    if module is not None:
        return module.__version__
    from importlib.metadata import version

    return version(package)


def entry_path(circuit: Circuit) -> Path | None:
    """The file of this circuit's entry (None: a circuit this cache does not key)."""
    text = circuit_text(circuit)
    return None if text is None else _entry_file(cache_dir(), text)


def _entry_file(folder: Path, text: str) -> Path:
    digest = hashlib.sha256((code_digest() + "\n" + text).encode()).hexdigest()[:32]
    return folder / "runs" / f"{digest}.json"


# ------------------------------------------------------------------ the layout
@dataclasses.dataclass(frozen=True)
class CachedOde:
    """The parts of a ``CircuitOde`` that a compiled run reads, rebuilt from an entry without
    sympy: states, start, switches, inputs, constants, the start branch ``code0`` and the
    traces (``trace``)."""

    circuit: Circuit
    state_names: list[str]
    y0: np.ndarray
    valve_names: list[str]
    switch_index: list[int]
    x_open_mm: list[float]
    inputs: list[Profile]
    constants: list[float]
    constant_labels: list[str]  # where each constant came from (``element.field``)
    code0: int
    traces: dict  # name -> list of (valve index or -1, "open"/"closed"/"", source text)

    def trace(self, name: str, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """A trace on a solution, as ``CircuitOde.trace``: t (s), y (states x times)."""
        if name in self.state_names:
            return y[self.state_names.index(name)]
        ys = [y[i] for i in range(len(self.state_names))]
        us = [np.interp(t, prof._t, prof._v) for prof in self.inputs]
        out = np.empty(len(t))
        for valve, branch, source in self.traces[name]:
            if valve < 0:
                mask = np.ones(len(t), bool)
            else:
                is_open = y[self.switch_index[valve]] > self.x_open_mm[valve]
                mask = is_open if branch == "open" else ~is_open
            if mask.any():
                fn = _trace_function(source)
                args = [a[mask] for a in ys] + [a[mask] for a in us] + list(self.constants)
                out[mask] = np.broadcast_to(np.asarray(fn(*args), float), (int(mask.sum()),))
        return out


@lru_cache(maxsize=1)
def _trace_namespace() -> dict:
    ns: dict = {}
    exec(_TRACE_IMPORTS, ns)  # noqa: S102 -- fixed text: the namespace of lambdify's numpy printer
    ns.update({"I": 1j, "Heaviside": ns["heaviside"]})
    return ns


@lru_cache(maxsize=512)
def _trace_function(source: str):
    """The function of a trace's text (written by ``layout`` from sympy's numpy printer)."""
    ns = dict(_trace_namespace())
    exec(compile(source, "<softvalve trace>", "exec"), ns)  # noqa: S102 -- text this package wrote
    return ns["_lambdifygenerated"]


def _names_resolve(source: str) -> bool:
    """True when every global name of ``source`` is in the trace namespace or a builtin."""
    import builtins

    def names(code):
        out = set(code.co_names)
        for const in code.co_consts:
            if hasattr(const, "co_names"):
                out |= names(const)
        return out

    code = compile(source, "<softvalve trace>", "exec")
    return all(n in _trace_namespace() or hasattr(builtins, n) or n == "_lambdifygenerated" for n in names(code))


@lru_cache(maxsize=1024)
def _trace_source(args: tuple, to_pos: tuple, expr) -> str | None:
    """The numpy function's text of a trace's law ``expr`` on the positional ``args`` (the
    state symbols replaced as ``to_pos`` says); None when it would need more than numpy.
    Cached: the circuits of a sweep share their laws' expressions."""
    import inspect

    import sympy as sp

    source = inspect.getsource(sp.lambdify(args, expr.xreplace(dict(to_pos)), "numpy"))
    return source if _names_resolve(source) else None


def layout(ode, code0: int) -> dict | None:
    """The entry's layout of an assembled ``CircuitOde`` (sympy: run on a miss only); None when
    a trace's text would need more than numpy."""
    import sympy as sp

    from analog.circuit.elements.base import Branched
    from analog.model.checks import ATMOSPHERE

    circuit = ode.circuit
    n = len(ode.state_symbols)
    to_pos = tuple(zip(ode.state_symbols, ode._args[:n]))
    traces = {}
    for name in circuit.trace_names():
        if name in ode.state_names:
            continue
        if name.startswith("p("):
            node = name[2:-1]
            law = sp.Integer(0) if node == ATMOSPHERE else circuit.symbols_and_laws[0].pressure(node)
        else:
            law = next(laws.traces[name] for laws in circuit.element_laws.values() if name in laws.traces)
        if isinstance(law, Branched):
            valve = ode.valve_names.index(law.switch)
            parts = [(valve, "open", law.opened), (valve, "closed", law.closed)]
        else:
            parts = [(-1, "", law)]
        texts = []
        for valve, branch, expr in parts:
            source = _trace_source(ode._args, to_pos, expr)
            if source is None:
                return None
            texts.append([valve, branch, source])
        traces[name] = texts
    return {
        "state_names": list(ode.state_names),
        "y0": [float(v) for v in ode.y0],
        "valve_names": list(ode.valve_names),
        "switch_index": [int(i) for i in ode.switch_index],
        "x_open_mm": [float(v) for v in ode.x_open_mm],
        "inputs": [list(map(list, p.points)) for p in ode.inputs],
        "constants": [float(v) for v in ode.constants],
        "constant_labels": list(ode.constant_labels),
        "code0": int(code0),
        "traces": traces,
    }


def cached_ode(circuit: Circuit, entry: dict) -> CachedOde:
    """The ``CachedOde`` of ``circuit`` from its entry's layout."""
    return CachedOde(
        circuit,
        list(entry["state_names"]),
        _read_only(np.array(entry["y0"], float)),
        list(entry["valve_names"]),
        [int(i) for i in entry["switch_index"]],
        [float(v) for v in entry["x_open_mm"]],
        [Profile(tuple(tuple(p) for p in pts)) for pts in entry["inputs"]],
        [float(v) for v in entry["constants"]],
        [str(v) for v in entry["constant_labels"]],
        int(entry["code0"]),
        {k: [tuple(part) for part in v] for k, v in entry["traces"].items()},
    )


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)  # shared by every run of the circuit in this process (``_READ``)
    return a


# ------------------------------------------------------------------ read and write
def load(circuit: Circuit):
    """(generated module, CachedOde) of this circuit from its entry, or None when there is no
    usable entry (none, unreadable, other code's, or its module gone). An entry read once is
    kept in this process (``_READ``): a circuit run again, as a study's repeats are, reads no
    file."""
    text = circuit_text(circuit)
    if text is None:
        return None
    folder = cache_dir()
    key = (str(folder), text)
    if key in _READ:
        module, ode = _READ[key]
        return module, dataclasses.replace(ode, circuit=circuit)
    path = _entry_file(folder, text)
    if not path.exists():
        return None
    try:
        entry = json.loads(path.read_text())
        name = entry["module"]
        module_path = folder / f"{name}.py"
        if not (isinstance(name, str) and name.startswith("softvalve_circuit_") and module_path.exists()):
            return None
        ode = cached_ode(circuit, entry)
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None
    module = import_generated(name, module_path)
    if len(_READ) >= MAX_READ:  # a scene sweep reads one entry a point: keep the latest
        _READ.clear()
    _READ[key] = (module, ode)
    return module, ode


def store(ode, module, code0: int) -> None:
    """Write the entry of ``ode.circuit`` (after a run that took the sympy path); nothing when
    the circuit or one of its traces cannot be kept this way."""
    path = entry_path(ode.circuit)
    if path is None:
        return
    entry = layout(ode, code0)
    if entry is None:
        return
    entry["module"] = module.__name__
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(entry))
    bound_entries(path.parent)


def bound_entries(folder: Path) -> None:
    """Remove the oldest quarter of the entries when there are more than ``MAX_ENTRIES``."""
    entries = [e for e in os.scandir(folder) if e.name.endswith(".json")]
    if len(entries) <= MAX_ENTRIES:
        return
    entries.sort(key=lambda e: e.stat().st_mtime)
    for e in entries[: len(entries) // 4]:
        try:
            os.unlink(e.path)
        except OSError:  # another process removed it first
            pass

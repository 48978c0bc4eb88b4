"""Generated, compiled code of one circuit structure, cached on disk.

``compiled_module(ode)`` renders the circuit's right-hand side and its exact Jacobian on every
combination of valve branches (``CircuitOde.expressions``, the same sympy laws the scipy back
end compiles) as numba functions ``rhs(code, t, y, u, kk, out)`` and ``jac(...)`` (``code``:
bit j set when valve j is open; ``kk``: the constants and their constant subexpressions, made
by the generated ``derived(k)``), writes them into a module named by the hash of its text, and
imports it. The integrators are not in it: they are compiled once for all circuits and take
these three functions as arguments (``kernel.py``, ``circuit_code.py``). numba compiles and
caches the module's functions in the cache folder, so a second process with the same circuit
structure loads machine code instead of compiling (the numbers are arguments: a new damping or
Q_in costs nothing).

Cache folder: ``run_cache.cache_dir()`` (``$SOFTVALVE_CACHE_DIR``, else
``$XDG_CACHE_HOME/softvalve-analog/compiled``, else ``~/.cache/softvalve-analog/compiled``); what
a run needs beside the module is kept there too (``run_cache``: a second run of the same
circuit skips sympy altogether).
"""

from __future__ import annotations

import hashlib
import inspect
import sys
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from analog.backends.atomic import write_atomic
from analog.backends.compiled.run_cache import LOADED as _LOADED
from analog.backends.compiled.run_cache import cache_dir, import_generated
from analog.model.derivative import derivative
from analog.model.params import ParameterError

#: circuits with more valves than this are refused: 2^n branch combinations are generated
MAX_VALVES = 6


class CompileError(ParameterError):
    """A circuit the compiled back end cannot generate code for (the message names why)."""


class KernelPrinter(PythonCodePrinter):
    """Python/numba text of the laws, with the powers written as the cheap operations they are:
    integer powers as products, x^(+-1/2) and x^(+-1/4) as (nested) square roots; a generic
    ``pow`` costs several times a square root in the kernel's inner loop."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.base, expr.exp
        b = self.parenthesize(base, 100)  # always parenthesised: the text is inserted verbatim
        if exp.is_Integer and 1 <= abs(int(exp)) <= 4:
            prod = "*".join([f"({b})"] * abs(int(exp)))
            return f"({prod})" if exp > 0 else f"(1.0/({prod}))"
        roots = {
            sp.Rational(1, 2): f"math.sqrt({b})",
            sp.Rational(-1, 2): f"(1.0/math.sqrt({b}))",
            sp.Rational(1, 4): f"math.sqrt(math.sqrt({b}))",
            sp.Rational(-1, 4): f"(1.0/math.sqrt(math.sqrt({b})))",
        }
        if exp in roots:
            return roots[exp]
        return super()._print_Pow(expr, rational)


def _printer_names(ode) -> dict[sp.Symbol, str]:
    n = len(ode.state_symbols)
    names = {}
    for i, sym in enumerate(ode._args):
        if i < n:
            names[sym] = f"y[{i}]"
    for i, sym in enumerate(ode.circuit.symbols_and_laws[0].input_symbols):
        names[sym] = f"u[{i}]"
    for i, sym in enumerate(ode.circuit.symbols_and_laws[0].constant_symbols):
        names[sym] = f"kk[{i}]"  # the constants lead the array of derived constants
    return names


def _text(printer, e, names) -> str:
    e = e.xreplace({s: sp.Symbol(n) for s, n in names.items() if s in e.free_symbols})
    out = printer.doprint(e)
    if "Piecewise" in out or "not supported" in out.lower():
        raise CompileError(f"the compiled back end cannot generate code for {e}")
    return out


def _hoist(e: sp.Expr, constants: set, hoisted: dict) -> sp.Expr:
    """``e`` with every largest subexpression of constants only replaced by a symbol of
    ``hoisted`` (expression -> symbol), so the field does not recompute it at every call.
    Only expressions are hoisted: a Piecewise's (expression, condition) pairs and its
    conditions are not numbers and stay where they are (their parts may be hoisted)."""
    if e.is_Atom:
        return e
    if isinstance(e, sp.Expr) and e.free_symbols <= constants:
        if e not in hoisted:
            hoisted[e] = sp.Symbol(f"h_{len(hoisted)}", real=True)
        return hoisted[e]
    return e.func(*[_hoist(a, constants, hoisted) for a in e.args])


def _combination_code(ode, code: int, names, derived: list[str], hoisted: dict, jacobian: bool = False) -> list[str]:
    """The lines of one branch combination: the field (``out[i] = ...``) or, with
    ``jacobian``, its Jacobian (``out[i, j] = ...``, exact, from the same expressions).
    Subexpressions that depend on constants only go to ``derived`` (computed once per run into
    ``kk``), the rest stay in the function."""
    branches = ["open" if (code >> j) & 1 else "closed" for j in range(len(ode.valve_names))]
    printer = KernelPrinter({"fully_qualified_modules": True})
    constants = set(ode.circuit.symbols_and_laws[0].constant_symbols)
    new = len(hoisted)
    exprs = ode.expressions(branches)
    n = len(exprs)
    targets = [f"out[{i}]" for i in range(n)]
    if jacobian:
        ys = ode._args[:n]
        exprs = [derivative(e, y) for e in exprs for y in ys]  # as the scipy back end's (assemble)
        targets = [f"out[{i}, {j}]" for i in range(n) for j in range(n)]
    exprs = [_hoist(e, constants, hoisted) for e in exprs]
    nk = len(ode.constants)  # kk = [the constants k..., the derived ones...]
    for e, sym in list(hoisted.items())[new:]:
        derived.append(_text(printer, e, names))
        names[sym] = f"kk[{nk + len(derived) - 1}]"
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(f"c{code}_"))
    constants |= set(hoisted.values())
    fixed: dict[sp.Symbol, str] = {}
    lines = []
    for sym, e in subs:
        local = {**names, **fixed}
        if e.free_symbols <= constants | set(fixed):
            derived.append(_text(printer, e, local))
            fixed[sym] = f"kk[{nk + len(derived) - 1}]"
        else:
            lines.append(f"{sym} = {_text(printer, e, local)}")
    for target, e in zip(targets, reduced):
        lines.append(f"{target} = {_text(printer, e, {**names, **fixed})}")
    return lines


def _branches(ode, names, derived: list[str], hoisted: dict, jacobian: bool) -> list[str]:
    """The body of ``rhs`` (or ``jac``): one block per branch combination."""
    nv = len(ode.valve_names)
    body = []
    for code in range(2**nv):
        keyword = "if" if code == 0 else "elif"
        body.append(f"    {keyword} code == {code}:" if nv else "    if True:")
        body += ["        " + ln for ln in _combination_code(ode, code, names, derived, hoisted, jacobian)]
        if not nv:
            break
    return body


def module_source(ode) -> str:
    """The generated module's text: ``rhs``, ``jac`` and ``derived`` of this circuit structure,
    the functions ``kernel``'s integrators take as arguments (of its signatures ``RHS``, ``JAC``
    and ``DERIVED``; compiled for them when first passed)."""
    nv = len(ode.valve_names)
    if nv > MAX_VALVES:
        listed = ", ".join(ode.valve_names)
        raise CompileError(f"circuit: {nv} valves ({listed}); the compiled back end takes at most {MAX_VALVES}")
    names = _printer_names(ode)
    derived: list[str] = []
    hoisted: dict = {}
    plain = '@nb.njit(cache=True, nogil=True, error_model="numpy")'
    body = [
        "",
        "",
        plain,
        "def rhs(code, t, y, u, kk, out):",
        '    """The circuit\'s right-hand side on branch combination ``code`` (generated);',
        '    kk: the derived constants of ``derived(k)``."""',
        *_branches(ode, names, derived, hoisted, False),
    ]
    body += [
        "",
        "",
        plain,
        "def jac(code, t, y, u, kk, out):",
        '    """The exact Jacobian d rhs / d y on branch combination ``code`` (generated)."""',
        *_branches(ode, names, derived, hoisted, True),
    ]
    nk = len(ode.constants)
    body += [
        "",
        "",
        plain,
        "def derived(k):",
        '    """The constants k followed by the laws\' constant subexpressions (generated)."""',
        f"    kk = np.empty({nk + len(derived)})",
        # a loop, not kk[:nk] = k: a slice assignment pulls in numba's broadcasting and its
        # error messages, ~8 s of compiling for every new structure (measured)
        f"    for i in range({nk}):",
        "        kk[i] = k[i]",
    ]
    body += [f"    kk[{nk + i}] = {text}" for i, text in enumerate(derived)]
    body += ["    return kk"]
    header = (
        f"# GENERATED by softvalve-analog (analog/backends/compiled/codegen.py) for one circuit structure;\n"
        f"# {len(ode.state_symbols)} states, {nv} valves, {len(ode.inputs)} inputs, {len(ode.constants)} "
        f"constants.\n"
        '"""One circuit structure\'s field, Jacobian and derived constants (generated)."""\n\n'
        "import math\n\nimport numba as nb\nimport numpy as np\n"
    )
    return header + "\n".join(body) + "\n"


_BY_STRUCTURE: dict[tuple, object] = {}


def _index_file(ode, folder: Path) -> Path:
    """The index entry of this structure: names the generated module, so that a later process
    finds it without rendering the source again (rendering costs ~0.4 s; this key ~20 ms). The
    key holds the structure in full (``srepr``) and the code that renders it."""
    import numba

    text = "\n".join((sp.srepr(ode.structure_key()), inspect.getsource(sys.modules[__name__]), numba.__version__))
    return folder / "index" / (hashlib.sha256(text.encode()).hexdigest()[:24] + ".txt")


def compiled_module(ode):
    """The imported generated module of this circuit structure (written to the cache if new)."""
    key = ode.structure_key()
    if key in _BY_STRUCTURE:
        return _BY_STRUCTURE[key]
    folder = cache_dir()
    (folder / "index").mkdir(parents=True, exist_ok=True)
    index = _index_file(ode, folder)
    if index.exists():  # rendered by an earlier process: import it as it is
        name = index.read_text().strip()
        path = folder / f"{name}.py"
        if name.startswith("softvalve_circuit_") and path.exists():
            module = import_generated(name, path)
            _BY_STRUCTURE[key] = module
            return module
    source = module_source(ode)
    import numba

    digest = hashlib.sha256((source + numba.__version__).encode()).hexdigest()[:20]
    name = f"softvalve_circuit_{digest}"
    path = folder / f"{name}.py"
    if name not in _LOADED and (not path.exists() or path.read_text() != source):
        write_atomic(path, source)
    module = import_generated(name, path)
    write_atomic(index, name + "\n")
    _BY_STRUCTURE[key] = module
    return module

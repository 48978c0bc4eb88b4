"""Generated, compiled code of one circuit structure, cached on disk.

``compiled_module(ode)`` renders the circuit's right-hand side and its exact Jacobian on every
combination of valve branches (``CircuitOde.expressions``, the same sympy laws the scipy back
end compiles) as numba functions ``rhs(code, t, y, u, kk, out)`` and ``jac(...)`` (``code``:
bit j set when valve j is open; ``kk``: the constants and their constant subexpressions, made
by the generated ``derived(k)``), the same field on scalars (``field_at``), one Dormand-Prince
step on scalars that calls it (``dp_step``, written from the kernel's tableau) and one Rodas4
step on scalars (``rodas_step``, calling the LU ``rodas_lu`` and solve ``rodas_solve`` shared by
every structure of its state count: ``scalar_lu``), writes them into a module named by the hash
of its text, and
imports it. The integrators are not in it: they are compiled once for all circuits and take
``rhs``, ``dp_step``, ``jac``, ``rodas_step`` and ``derived`` as arguments (``kernel.py``,
``circuit_code.py``). numba compiles and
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
from analog.backends.compiled import run_cache
from analog.backends.compiled.run_cache import LOADED as _LOADED
from analog.backends.compiled.run_cache import cache_dir, import_generated
from analog.backends.compiled import scalar_lu
from analog.backends.compiled.scalar_lu import lu_name, tuple_text, w_names
from analog.model.derivative import derivative
from analog.model.params import ParameterError

#: circuits with more valves than this are refused: 2^n branch combinations are generated
MAX_VALVES = 6
#: the decorator of the functions the kernel calls every step (``rhs``, ``jac``, ``field_at``,
#: ``dp_step``, ``rodas_step``): numba's reference counting off, as the kernel's steps
#: (``kernel.py``, "Reference counts"): they make no array and only borrow the kernel's arrays
UNCOUNTED = '@nb.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)'


class CompileError(ParameterError):
    """A circuit the compiled back end cannot generate code for (the message names why)."""


class KernelPrinter(PythonCodePrinter):
    """Python/numba text of the laws, with the powers written as the cheap operations they are:
    integer powers as products, x^(p/2) and x^(p/4) (|p| / 2 or |p| / 4 up to 4) as products
    with (nested) square roots; a generic ``pow`` costs several times a square root in the
    kernel's inner loop. The Jacobians hold such powers (x^(3/2), x^(5/4): the derivatives of
    the square and fourth roots of the laws): 750 calls of the single valve's take 0.83 of the
    time with ``pow`` on its closed branch (one power) and 0.59 on its open one (two)
    (``docs/benchmarks/jacobian_powers.md``). The products agree with ``pow`` to a few units in
    the last place, and alike at +0, inf and below 0 (NaN); at -0 a root keeps the zero's sign
    (IEEE), as the roots written before did. ``tests/test_kernel_printer.py`` checks them."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.base, expr.exp
        b = self.parenthesize(base, 100)  # always parenthesised: the text is inserted verbatim
        if exp.is_Integer and 1 <= abs(int(exp)) <= 4:
            prod = "*".join([f"({b})"] * abs(int(exp)))
            return f"({prod})" if exp > 0 else f"(1.0/({prod}))"
        if exp.is_Rational and exp.q in (2, 4) and abs(exp) <= 4:
            # x^(p/q) = x^n * x^(r/q) with n = |p| // q whole powers and r / q in {1/4, 1/2, 3/4}
            n, r = divmod(abs(int(exp.p)), int(exp.q))
            root = {1: f"math.sqrt(math.sqrt({b}))", 2: f"math.sqrt({b})"}
            root[3] = f"({root[2]}*{root[1]})"
            quarters = r * (4 // int(exp.q))
            factors = [f"({b})"] * n + [root[quarters]]
            prod = "*".join(factors)
            if len(factors) == 1:  # a root alone, written as before
                return prod if exp > 0 else f"(1.0/{prod})"
            return f"({prod})" if exp > 0 else f"(1.0/({prod}))"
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


def _expressions(ode, code: int, jacobian: bool) -> list:
    """Branch combination ``code``'s field (or, with ``jacobian``, its Jacobian row by row,
    exact, from the same expressions, as the scipy back end's ``assemble``)."""
    exprs = ode.expressions(["open" if (code >> j) & 1 else "closed" for j in range(len(ode.valve_names))])
    if jacobian:
        ys = ode._args[: len(exprs)]
        exprs = [derivative(e, y) for e in exprs for y in ys]
    return exprs


def _hoisted(ode, exprs: list, names, derived: list[str], hoisted: dict) -> list:
    """``exprs`` with their constant subexpressions hoisted (``_hoist``), each new one added to
    ``derived`` and named in ``names`` by its ``kk`` text (on hoisted ones again, at most a
    subexpression that the rebuilt expression shows anew)."""
    constants = set(ode.circuit.symbols_and_laws[0].constant_symbols)
    printer = KernelPrinter({"fully_qualified_modules": True})
    new = len(hoisted)
    exprs = [_hoist(e, constants, hoisted) for e in exprs]
    nk = len(ode.constants)  # kk = [the constants k..., the derived ones...]
    for e, sym in list(hoisted.items())[new:]:
        derived.append(_text(printer, e, names))
        names[sym] = f"kk[{nk + len(derived) - 1}]"
    return exprs


def _reduce(ode, exprs: list, prefix: str, names, derived: list[str], hoisted: dict):
    """``exprs`` as (subs, reduced, fixed): the common subexpressions kept in the function
    (named ``prefix`` and a number), the outputs in their terms, and the constant
    subexpressions moved to ``derived`` (computed once per run into ``kk``) by symbol -> their
    ``kk`` text."""
    constants = set(ode.circuit.symbols_and_laws[0].constant_symbols)
    printer = KernelPrinter({"fully_qualified_modules": True})
    exprs = _hoisted(ode, exprs, names, derived, hoisted)
    nk = len(ode.constants)  # kk = [the constants k..., the derived ones...]
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix))
    constants |= set(hoisted.values())
    fixed: dict[sp.Symbol, str] = {}
    kept = []
    for sym, e in subs:
        if e.free_symbols <= constants | set(fixed):
            derived.append(_text(printer, e, {**names, **fixed}))
            fixed[sym] = f"kk[{nk + len(derived) - 1}]"
        else:
            kept.append((sym, e))
    return kept, reduced, fixed


def _combination(ode, code: int, names, derived: list[str], hoisted: dict, jacobian: bool = False):
    """One branch combination's field (or Jacobian) as ``_reduce``'s parts."""
    return _reduce(ode, _expressions(ode, code, jacobian), f"c{code}_", names, derived, hoisted)


def _render(parts, targets: list[str], names, zeros: bool = True) -> list[str]:
    """The lines of one combination's ``parts`` (``_combination``): its subexpressions, then
    ``target = ...`` for each output, with the symbols printed by ``names``; ``zeros=False``:
    not for an output that is identically zero (the caller has zeroed the targets)."""
    kept, reduced, fixed = parts
    printer = KernelPrinter({"fully_qualified_modules": True})
    local = {**names, **fixed}
    lines = [f"{sym} = {_text(printer, e, local)}" for sym, e in kept]
    outputs = [(target, e) for target, e in zip(targets, reduced) if zeros or e != 0]
    return lines + [f"{target} = {_text(printer, e, local)}" for target, e in outputs]


def _branches(ode, names, derived: list[str], hoisted: dict, jacobian: bool) -> tuple[list[str], list]:
    """The body of ``rhs`` (or ``jac``): one block per branch combination; and each
    combination's parts (``_combination``), for the scalar field ``field_at``."""
    nv, n = len(ode.valve_names), len(ode.state_symbols)
    if jacobian:
        return _jacobian_body(ode, names, derived, hoisted), []
    targets = [f"out[{i}]" for i in range(n)]
    body, all_parts = [], []
    for code in range(2**nv if nv else 1):
        keyword = "if" if code == 0 else "elif"
        body.append(f"    {keyword} code == {code}:" if nv else "    if True:")
        parts = _combination(ode, code, names, derived, hoisted, jacobian)
        body += ["        " + ln for ln in _render(parts, targets, names)]
        all_parts.append(parts)
    return body, all_parts


def _jacobian_body(ode, names, derived: list[str], hoisted: dict) -> list[str]:
    """The body of ``jac``: its entries zeroed in one loop; those that are one expression on
    every branch combination (a dome's row is the same whichever valves are open) computed
    once; each combination's block sets the rest. Each assignment and operation is typed and
    lowered on its own in a new structure's compile: zero entries and the copies of the common
    ones were most of the sequencer's Jacobian (1.6 CPU s)."""
    nv, n = len(ode.valve_names), len(ode.state_symbols)
    targets = [f"out[{i}, {j}]" for i in range(n) for j in range(n)]
    codes = range(2**nv if nv else 1)
    exprs = [_hoisted(ode, _expressions(ode, code, True), names, derived, hoisted) for code in codes]
    common = [k for k in range(n * n) if all(e[k] == exprs[0][k] for e in exprs[1:])]
    rest = [k for k in range(n * n) if k not in common]
    body = [f"    for i in range({n}):", f"        for j in range({n}):", "            out[i, j] = 0.0"]
    parts = _reduce(ode, [exprs[0][k] for k in common], "s_", names, derived, hoisted)
    body += ["    " + ln for ln in _render(parts, [targets[k] for k in common], names, zeros=False)]
    if not rest:
        return body
    for code, es in enumerate(exprs):
        body.append(f"    {'if' if code == 0 else 'elif'} code == {code}:")
        parts = _reduce(ode, [es[k] for k in rest], f"c{code}_", names, derived, hoisted)
        # "pass": a combination whose other entries are all zero
        body += ["        " + ln for ln in _render(parts, [targets[k] for k in rest], names, zeros=False) or ["pass"]]
    return body


def _scalar_names(ode, names) -> dict:
    """``names`` with the states and inputs as the scalars ``y_i``, ``u_i`` (the arguments of
    ``field_at``). The printer orders a product's factors and a sum's terms by the symbols'
    names: ``y_i`` and ``u_i`` sort among the others as ``y[i]`` and ``u[i]`` do (they differ
    from them only after the first letter, where only their own kind compares), so ``field_at``
    does the arithmetic of ``rhs`` in the same order and gives the same numbers to the bit."""
    scalar = dict(names)
    for sym, text in names.items():
        if text.startswith(("y[", "u[")):
            scalar[sym] = f"{text[0]}_{text[2:-1]}"
    return scalar


def _field_at(ode, names, all_parts) -> list[str]:
    """``field_at(code, y_0, ..., u_0, ..., kk)``: the field on branch combination ``code`` as a
    tuple of scalars, from the same parts as ``rhs``; NaN for a code outside the combinations."""
    n, nv = len(ode.state_symbols), len(ode.valve_names)
    args = [f"y_{i}" for i in range(n)] + [f"u_{i}" for i in range(len(ode.inputs))]
    scalar = _scalar_names(ode, names)
    result = "(" + "".join(f"f_{i}, " for i in range(n)) + ")"
    body = [
        "",
        "",
        UNCOUNTED,
        f"def field_at(code, {', '.join(args)}, kk):",
        '    """The field on branch combination ``code`` as a tuple of scalars (generated, as ``rhs``)."""',
    ]
    for code, parts in enumerate(all_parts):
        body.append(f"    {'if' if code == 0 else 'elif'} code == {code}:" if nv else "    if True:")
        body += ["        " + ln for ln in _render(parts, [f"f_{i}" for i in range(n)], scalar)]
        body.append(f"        return {result}")
    return body + [f"    return {'(' + 'math.nan, ' * n + ')'}"]


def _weighted(coefficients, terms: list[str]) -> str:
    """c_0 t_0 + c_1 t_1 + ... in this order, the zero weights left out; "0.0" for none. The
    kernel's loops sum ``acc = 0.0; acc += c[j] * K[j, i]`` over every weight: the same numbers
    up to the sign of a zero while the stages are finite (0.0 + x and x + 0.0 * t are x for
    finite x and t, but -0.0; a stage that is not finite makes the step's error NaN all the
    same, through the weights that are not zero, and the step is rejected), for
    fewer operations, each of which numba types and lowers on its own in a new structure's
    compile (``docs/benchmarks/structure_compile.md``)."""
    kept = [f"{float(c)!r} * {t}" for c, t in zip(coefficients, terms) if c != 0.0]
    return " + ".join(kept) if kept else "0.0"


def _dp_step(ode) -> list[str]:
    """``dp_step(code, h, y, K, U, kk, ynew, ytmp, rtol, atol)``: one Dormand-Prince 5(4) step on
    local scalars (``kernel.STEP``): K[0] given; stages 2-7 into K[1:7], the 5th-order solution
    into ynew, the 6th stage's state into ytmp; returns the scaled error norm. U[s]: the inputs
    at stage s's time (``kernel._stage_inputs``). The same sums, in the same order, as the
    kernel's ``_dp_solution``, ``_dp_stages`` and ``_norm`` less the zero weights (``_weighted``):
    the same numbers up to the sign of a zero."""
    from analog.backends.compiled.kernel import DP_TABLEAU

    dp_a, dp_b, dp_e = DP_TABLEAU
    n, ni = len(ode.state_symbols), len(ode.inputs)
    lines = [f"y_{i} = y[{i}]" for i in range(n)] + [f"k0_{i} = K[0, {i}]" for i in range(n)]

    def call(s: int, state: str) -> str:
        ks = "".join(f"k{s}_{i}, " for i in range(n))
        args = [f"{state}_{i}" for i in range(n)] + [f"U[{s}, {m}]" for m in range(ni)]
        return f"({ks}) = field_at(code, {', '.join(args)}, kk)"

    for s in range(1, 6):
        lines += [f"z_{i} = y_{i} + h * ({_weighted(dp_a[s, :s], [f'k{j}_{i}' for j in range(s)])})" for i in range(n)]
        lines.append(call(s, "z"))
    lines += [f"n_{i} = y_{i} + h * ({_weighted(dp_b[:6], [f'k{j}_{i}' for j in range(6)])})" for i in range(n)]
    lines.append(call(6, "n"))
    lines.append("s = 0.0")
    for i in range(n):
        lines.append(f"e = h * ({_weighted(dp_e, [f'k{j}_{i}' for j in range(7)])})")
        lines.append(f"sc = atol + rtol * max(abs(y_{i}), abs(n_{i}))")
        lines.append("s += (e / sc) ** 2")
    for i in range(n):
        lines += [f"K[{j}, {i}] = k{j}_{i}" for j in range(1, 7)]
        lines += [f"ynew[{i}] = n_{i}", f"ytmp[{i}] = z_{i}"]
    lines.append(f"return math.sqrt(s / {n})")
    return [
        "",
        "",
        UNCOUNTED,
        "def dp_step(code, h, y, K, U, kk, ynew, ytmp, rtol, atol):",
        '    """One Dormand-Prince step on scalars (generated): stages into K[1:7], solution into ynew,',
        '    the 6th stage\'s state into ytmp; the scaled error norm."""',
        *["    " + ln for ln in lines],
    ]


def _rodas_step(ode) -> list[str]:
    """``rodas_step(code, h, y, f0, T, J, U, kk, ynew, fnew, err, C)``: one Rodas4 step on local
    scalars (``kernel.RODAS``), from J, the Jacobian at the step's start (the kernel's call of
    ``jac``): W = I / (h gamma) - J factored and the six stages solved on scalars, the
    4th-order solution into ynew, f there into fnew, the last stage (the error estimate) into
    err, the continuous extension's coefficients into C; False when W is singular. U[s]: the
    inputs at stage s's time, U[6] at the step's end (``kernel._rodas_inputs``). The operations
    of ``kernel._rodas_step`` with ``_lu`` and ``_lusolve`` in their order, less the ones whose
    term is a zero (``_weighted``; h d_s T without inputs): the same numbers up to the sign of a
    zero."""
    from analog.backends.compiled.kernel import RODAS_SCALAR_STATES, RODAS_TABLEAU

    gamma, d_time, a_stage, c_stage, h_dense = RODAS_TABLEAU  # the stages' times: the kernel's (U)
    n, ni = len(ode.state_symbols), len(ode.inputs)
    head = [
        "",
        "",
        UNCOUNTED,
        "def rodas_step(code, h, y, f0, T, J, U, kk, ynew, fnew, err, C):",
    ]
    if n > RODAS_SCALAR_STATES:
        return head + [
            '    """Not generated for this many states: the kernel\'s Rodas4 step runs on arrays',
            '    (``kernel.RODAS_SCALAR_STATES``) and never calls it."""',
            "    return False",
        ]
    # df/dt (T) is zero without inputs (``kernel._time_slope``): its terms only where there are inputs
    timed = ni > 0
    lines = [f"y_{i} = y[{i}]" for i in range(n)] + ([f"T_{i} = T[{i}]" for i in range(n)] if timed else [])
    lines.append(f"fac = 1.0 / (h * {float(gamma)!r})")
    lines += [f"w_{i}_{j} = {'fac' if i == j else '0.0'} - J[{i}, {j}]" for i in range(n) for j in range(n)]
    lines += [f"ok, w, p = rodas_lu({tuple_text(w_names(n))})", "if not ok:", "    return False"]

    def call(s: int, state: str) -> str:
        fs = "".join(f"g_{i}, " for i in range(n))
        args = [f"{state}_{i}" for i in range(n)] + [f"U[{s}, {m}]" for m in range(ni)]
        return f"({fs}) = field_at(code, {', '.join(args)}, kk)"

    for s in range(6):
        if s == 0:
            lines += [f"g_{i} = f0[{i}]" for i in range(n)]
        else:
            weights = a_stage[s, :s]
            lines += [f"z_{i} = y_{i} + ({_weighted(weights, [f'k{j}_{i}' for j in range(s)])})" for i in range(n)]
            lines.append(call(s, "z"))
        if timed:
            lines.append(f"hd = h * {float(d_time[s])!r}")
        for i in range(n):
            stage = f"g_{i}"
            if s > 0:
                stage += f" + ({_weighted(c_stage[s, :s], [f'k{j}_{i}' for j in range(s)])}) / h"
            if timed:
                stage += f" + hd * T_{i}"
            lines.append(f"k{s}_{i} = {stage}")
        ks = tuple_text([f"k{s}_{i}" for i in range(n)])
        lines.append(f"{ks} = rodas_solve({ks}, w, p)")
    lines += [f"n_{i} = z_{i} + k5_{i}" for i in range(n)]
    lines.append(call(6, "n"))
    for i in range(n):
        d1 = _weighted(h_dense[0], [f"k{j}_{i}" for j in range(5)])
        d2 = _weighted(h_dense[1], [f"k{j}_{i}" for j in range(5)])
        lines += [f"ynew[{i}] = n_{i}", f"err[{i}] = k5_{i}", f"fnew[{i}] = g_{i}"]
        lines += [f"d1 = {d1}", f"d2 = {d2}"]
        lines += [f"C[0, {i}] = n_{i} - y_{i} + d1", f"C[1, {i}] = d2 - d1", f"C[2, {i}] = -d2"]
    lines.append("return True")
    shared = [
        "",
        "",
        f"# W = L U and W x = b on scalars, shared by every structure of {n} states (``scalar_lu``)",
        f"rodas_lu, rodas_solve = lu_functions({n}, {lu_name(n)!r})",
    ]
    return (
        shared
        + head
        + [
            '    """One Rodas4 step on scalars (generated) from the Jacobian J: solution into ynew, f there',
            '    into fnew, the error estimate into err, the continuous extension into C; False: W singular."""',
            *["    " + ln for ln in lines],
        ]
    )


def module_source(ode) -> str:
    """The generated module's text: ``rhs``, ``jac``, ``dp_step``, ``rodas_step`` and ``derived``
    of this circuit structure, the functions ``kernel``'s integrators take as arguments (of its
    signatures ``RHS``, ``JAC``, ``STEP``, ``RODAS`` and ``DERIVED``; compiled for them when first
    passed), and ``field_at``, the field on scalars that ``dp_step`` and ``rodas_step`` call
    directly; ``rodas_step`` calls the LU and solve of every structure of its state count
    (``scalar_lu``)."""
    from analog.backends.compiled.kernel import RODAS_SCALAR_STATES

    nv = len(ode.valve_names)
    if nv > MAX_VALVES:
        listed = ", ".join(ode.valve_names)
        raise CompileError(f"circuit: {nv} valves ({listed}); the compiled back end takes at most {MAX_VALVES}")
    names = _printer_names(ode)
    derived: list[str] = []
    hoisted: dict = {}
    plain = '@nb.njit(cache=True, nogil=True, error_model="numpy")'
    _, field_parts = _branches(ode, names, derived, hoisted, False)
    n, ni = len(ode.state_symbols), len(ode.inputs)
    values = "".join(f"f_{i}, " for i in range(n))
    at = [f"y[{i}]" for i in range(n)] + [f"u[{m}]" for m in range(ni)]
    body = [
        "",
        "",
        UNCOUNTED,
        "def rhs(code, t, y, u, kk, out):",
        '    """The circuit\'s right-hand side on branch combination ``code`` (generated);',
        '    kk: the derived constants of ``derived(k)``."""',
        # the field is written once, in field_at: a second copy here doubled every new
        # structure's compile (six valves: 86 CPU s each), for the same numbers to the bit
        f"    ({values}) = field_at(code, {', '.join(at)}, kk)",
        *[f"    out[{i}] = f_{i}" for i in range(n)],
    ]
    body += [
        "",
        "",
        UNCOUNTED,
        "def jac(code, t, y, u, kk, out):",
        '    """The exact Jacobian d rhs / d y on branch combination ``code`` (generated)."""',
        *_branches(ode, names, derived, hoisted, True)[0],
    ]
    body += _field_at(ode, names, field_parts) + _dp_step(ode) + _rodas_step(ode)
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
        '"""One circuit structure\'s field, Jacobian, Dormand-Prince and Rodas4 steps and derived constants '
        '(generated)."""\n\n'
        "import math\n\nimport numba as nb\nimport numpy as np\n"
    )
    if n <= RODAS_SCALAR_STATES:  # the Rodas4 step on scalars calls the shared LU
        header += "\nfrom analog.backends.compiled.scalar_lu import lu_functions\n"
    return header + "\n".join(body) + "\n"


_BY_STRUCTURE: dict[tuple, object] = {}


def _index_file(ode, folder: Path) -> Path:
    """The index entry of this structure: names the generated module, so that a later process
    finds it without rendering the source again (rendering costs ~0.4 s; this key ~20 ms). The
    key holds the structure in full (``srepr``), the code that renders it and the Dormand-Prince
    and Rodas4 coefficients ``dp_step`` and ``rodas_step`` are written from."""
    import numba

    from analog.backends.compiled import kernel

    # dp_step's and rodas_step's sums are written from them (Rodas4's gamma is a float, the rest arrays)
    gamma, *rodas = kernel.RODAS_TABLEAU
    arrays = [a.tolist() for a in (*kernel.DP_TABLEAU, *rodas)]
    tableau = repr([arrays, gamma, kernel.RODAS_SCALAR_STATES])
    code = inspect.getsource(sys.modules[__name__]) + inspect.getsource(scalar_lu)  # what writes the text
    parts = (sp.srepr(ode.structure_key()), code, tableau, numba.__version__)
    text = "\n".join(parts)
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
        run_cache.WRITTEN.add(name)
    module = import_generated(name, path)
    write_atomic(index, name + "\n")
    _BY_STRUCTURE[key] = module
    return module

"""The one ODE assembler: a circuit's right-hand side and analytic Jacobian, built symbolically
from the element laws, compiled once per circuit structure and branch combination.

States y = [pressures of ``circuit.state_nodes()`` (kPa) ..., the elements' own states (a
valve's dome position, mm) in element order]. A node's rate is (sum of flows into it) / C(p),
with C(p) the sum of the capacitances the elements put there. Laws that jump at a valve's
x_open (``Branched``) are resolved per combination of valve branches: each combination is a
smooth field, integrated between x_open events (``integrate.py``).

The expressions use positional symbols for every number (``circuit.symbols``), so the compiled
code depends on the structure only; it is cached with the expressions themselves as the key
(sympy's structural hash and equality: a lookup costs well under a millisecond, where ``srepr``
took several) and the numbers are passed as arguments. A sweep over damping or Q_in compiles once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp

from analog.circuit.circuit import Circuit
from analog.circuit.elements.base import Branched, Law
from analog.model import physics as ph
from analog.model.derivative import jacobian as symbolic_jacobian
from analog.model.checks import ATMOSPHERE
from analog.model.memo import memo

#: Compiled (rhs, jac) per (structure, branches); bounded so a long session cannot grow it
#: without limit (a structure costs about 10-50 ms to compile).
_CACHE: dict[tuple, tuple[Callable, Callable]] = {}
_TRACE_CACHE: dict[tuple, Callable] = {}
MAX_CACHED = 512


def _resolve(law, branches) -> sp.Expr:
    return law.pick(branches) if isinstance(law, Branched) else law


def _lambdify(args, exprs, flavour: str) -> Callable:
    return sp.lambdify(args, exprs, flavour, cse=True)


@dataclass
class CircuitOde:
    """A circuit's ODE: state names and start, valve switches, inputs and constants, and the
    compiled field per branch combination (``functions``)."""

    circuit: Circuit
    state_names: list[str]
    state_symbols: list[sp.Symbol]
    y0: np.ndarray
    valve_names: list[str]
    switch_index: list[int]  # index into y of each valve's dome position
    x_open_mm: list[float]
    inputs: list  # Profiles evaluated at t
    constants: list[float]
    _args: tuple  # (y..., u..., k...) symbols
    _rates: list  # per state: callable branches -> expression
    _compiled: dict = field(default_factory=dict)  # branches -> (rhs, jac) of this circuit

    @property
    def constant_labels(self) -> list[str]:
        """Where each of ``constants`` came from (``element.field``), in their order."""
        return self.circuit.symbols_and_laws[0].constant_labels

    def branch_map(self, branches: Sequence[str]) -> dict[str, str]:
        """Valve name -> branch, from a sequence in ``valve_names`` order."""
        return dict(zip(self.valve_names, branches))

    def expressions(self, branches: Sequence[str]) -> list[sp.Expr]:
        """The rates of every state on this branch combination, in positional symbols."""
        bm = self.branch_map(branches)
        return [rate(bm) for rate in self._rates]

    def structure_key(self) -> tuple:
        """A key equal for two circuits exactly when their ODEs have the same structure (the
        expressions on every branch combination, in positional symbols)."""
        if "structure" not in self._compiled:
            combos = [
                ["open" if (code >> j) & 1 else "closed" for j in range(len(self.valve_names))]
                for code in range(2 ** len(self.valve_names))
            ]
            self._compiled["structure"] = (self._args, tuple(tuple(self.expressions(c)) for c in combos))
        return self._compiled["structure"]

    def functions(self, branches: Sequence[str]) -> tuple[Callable, Callable]:
        """(rhs(t, y) -> list, jac(t, y) -> nested list) on this branch combination.

        Python floats throughout, so an overflow in a trial stage raises instead of warning;
        it comes back as NaN, which the step control rejects like any bad step.
        """
        combo = tuple(branches)
        if combo in self._compiled:
            return self._compiled[combo]
        exprs = self.expressions(branches)
        key = (self._args, tuple(exprs))

        def compile_laws():
            ys = self._args[: len(self.state_symbols)]
            jac = symbolic_jacobian(exprs, ys)  # almost everywhere: a user's sign() has no impulse here
            return _lambdify(self._args, exprs, "math"), _lambdify(self._args, jac, "math")

        f, j = memo(_CACHE, key, compile_laws, MAX_CACHED)
        n = len(self.state_symbols)
        nan_f, nan_j = [math.nan] * n, [[math.nan] * n for _ in range(n)]
        k = list(self.constants)
        inputs = list(self.inputs)
        bad = (OverflowError, ZeroDivisionError, ValueError)

        if inputs:

            def rhs(t, y):
                try:
                    return f(*y.tolist(), *[u(t) for u in inputs], *k)
                except bad:
                    return nan_f

            def jacobian(t, y):
                try:
                    return j(*y.tolist(), *[u(t) for u in inputs], *k)
                except bad:
                    return nan_j
        else:

            def rhs(t, y):
                try:
                    return f(*y.tolist(), *k)
                except bad:
                    return nan_f

            def jacobian(t, y):
                try:
                    return j(*y.tolist(), *k)
                except bad:
                    return nan_j

        self._compiled[combo] = (rhs, jacobian)
        return rhs, jacobian

    def initial_branches(self) -> list[str]:
        """Branch of each valve at t = 0: open above x_open; exactly on x_open, the branch the
        dome moves into (the closed field's velocity there; an event at a segment's start is
        never seen, solve_ivp needs a sign change)."""
        branches = [ph.OPEN if self.y0[k] > xo else ph.CLOSED for k, xo in zip(self.switch_index, self.x_open_mm)]
        if any(self.y0[k] == xo for k, xo in zip(self.switch_index, self.x_open_mm)):
            rhs, _ = self.functions(branches)
            dy = rhs(0.0, self.y0)
            for j, (k, xo) in enumerate(zip(self.switch_index, self.x_open_mm)):
                if self.y0[k] == xo and dy[k] > 0:
                    branches[j] = ph.OPEN
        return branches

    def trace(self, name: str, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """A trace (``p(node)``, ``x(valve)``, ``q(element)``, ``r(pinch)``) on a solution:
        t (s) and y (states x times). The branch of a valve's laws is chosen by its x against
        x_open at each sample, as ngspice's ternary does."""
        if name in self.state_names:
            return y[self.state_names.index(name)]
        if name.startswith("p("):
            node = name[2:-1]
            expr = sp.Integer(0) if node == ATMOSPHERE else self.circuit.symbols_and_laws[0].pressure(node)
            law = expr
        else:
            law = next(laws.traces[name] for laws in self.circuit.element_laws.values() if name in laws.traces)
        ys = [y[i] for i in range(len(self.state_symbols))]
        us = [np.interp(t, prof._t, prof._v) for prof in self.inputs]
        out = np.empty(len(t))
        if isinstance(law, Branched):
            k = self.switch_index[self.valve_names.index(law.switch)]
            is_open = y[k] > self.x_open_mm[self.valve_names.index(law.switch)]
            parts: tuple[tuple[sp.Expr, np.ndarray], ...] = ((law.opened, is_open), (law.closed, ~is_open))
        else:
            parts = ((law, np.ones(len(t), bool)),)
        for expr, mask in parts:
            if mask.any():
                fn = self._trace_fn(expr)
                args = [a[mask] for a in ys] + [a[mask] for a in us] + list(self.constants)
                out[mask] = np.broadcast_to(np.asarray(fn(*args), float), (int(mask.sum()),))
        return out

    def _trace_fn(self, expr: sp.Expr) -> Callable:
        # keyed on the law as the element wrote it: the positional substitution is sympy work
        # (~0.1 ms a trace), done once per structure like the lambdify
        key = (self._args, tuple(self.state_symbols), expr)

        def compile_trace():
            e = expr.xreplace(dict(zip(self.state_symbols, self._args[: len(self.state_symbols)])))
            return _lambdify(self._args, e, "numpy")

        return memo(_TRACE_CACHE, key, compile_trace, MAX_CACHED)


# Circuits of one structure share their laws' expressions (the elements' laws are cached on
# symbols, not values), so the assembled rates are looked up rather than rebuilt in sympy.
@lru_cache(maxsize=4096)
def _node_rate(terms: tuple, caps: tuple, to_pos: tuple) -> sp.Expr:
    """Net inflow over capacitance of a node, in positional symbols: terms are (sign, flow)."""
    net = sp.Add(*[sign * law for sign, law in terms])
    return (net / sp.Add(*caps)).xreplace(dict(to_pos))


@lru_cache(maxsize=4096)
def _positional(expr: sp.Expr, to_pos: tuple) -> sp.Expr:
    """``expr`` with the state symbols replaced by positional ones."""
    return expr.xreplace(dict(to_pos))


def assemble(circuit: Circuit) -> CircuitOde:
    """The ODE of ``circuit`` (see the module docstring)."""
    s, laws = circuit.symbols_and_laws
    nodes = circuit.state_nodes()
    node_syms = [s.pressure(n) for n in nodes]
    names = [f"p({n})" for n in nodes]
    y0 = [circuit.p0(n) for n in nodes]
    state_laws = []
    valve_names, switch_index, x_open = [], [], []
    for e in circuit.elements:
        el = laws[e.name]
        for st in el.states:
            names.append(st.trace)
            y0.append(st.initial)
            state_laws.append(st)
        if el.switch is not None:
            valve_names.append(e.name)
            x_open.append(el.switch.x_open_mm)
    state_syms = node_syms + [st.symbol for st in state_laws]
    for v in valve_names:
        switch = laws[v].switch
        assert switch is not None  # valve_names holds the switched elements only
        sym = switch.symbol
        switch_index.append(state_syms.index(sym))
    positional = [sp.Symbol(f"y_{i}", real=True) for i in range(len(state_syms))]
    to_pos = dict(zip(state_syms, positional))
    inflows: dict[str, list[tuple[int, Law]]] = {n: [] for n in nodes}
    caps: dict[str, list[sp.Expr]] = {n: [] for n in nodes}
    for e in circuit.elements:
        el = laws[e.name]
        for fl in el.flows:
            if fl.a in inflows:
                inflows[fl.a].append((-1, fl.rate))
            if fl.b in inflows:
                inflows[fl.b].append((+1, fl.rate))
        for node, c in el.capacitances:
            if node in caps:  # a capacitance on a pressure-driven node changes nothing there
                caps[node].append(c)

    pos = tuple(to_pos.items())

    def node_rate(n):
        cap = tuple(caps[n])
        terms = inflows[n]
        return lambda bm: _node_rate(tuple((sign, _resolve(law, bm)) for sign, law in terms), cap, pos)

    def state_rate(st):
        return lambda bm: _positional(_resolve(st.rate, bm), pos)

    rates = [node_rate(n) for n in nodes] + [state_rate(st) for st in state_laws]
    args = tuple(positional) + tuple(s.input_symbols) + tuple(s.constant_symbols)
    return CircuitOde(
        circuit,
        names,
        state_syms,
        np.array(y0, float),
        valve_names,
        switch_index,
        x_open,
        list(s.inputs),
        list(s.constants),
        args,
        rates,
    )

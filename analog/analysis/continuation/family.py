"""A circuit as a family of vector fields in one or two parameters, per valve branch combination.

The assembled ODE (``backends/ode/assemble``) writes every number of the circuit as a positional
constant ``k_i`` labelled ``element.field``; a parameter (``circuit.parameters``) is the set of
constants with its label. Here the rates are compiled once per structure and combination with
the constants as arguments, together with their analytic Jacobian in the states and their
derivative in each parameter (sympy, exact), so a continuation step costs a few microseconds of
field evaluation. Inputs over time are frozen at ``t_s`` (a steady state or a cycle is one of
frozen inputs); the parameters themselves are held constant.

Units: states as the ODE's (kPa for node pressures, mm for dome positions); rates per second;
parameters in their fields' units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from collections.abc import Callable, Sequence

import numpy as np
import sympy as sp

from analog.backends.ode.assemble import CircuitOde, assemble
from analog.circuit.circuit import Circuit
from analog.circuit.parameters import label_of, value_of, with_value
from analog.model import physics as ph
from analog.model.derivative import jacobian as symbolic_jacobian
from analog.model.params import ParameterError


#: A state y of the family (kPa, mm): a tuple or list, or an array (a slice of the continuation's unknowns).
StateVector = Sequence[float] | np.ndarray

#: Up to this many states the derivative tensors are differentiated exactly (sympy).
EXACT_TENSOR_STATES = 3


@dataclass(frozen=True)
class Compiled:
    """Compiled functions of one structure and branch combination, all with arguments
    (y..., u..., k...): the rates f, their Jacobian in y, and the derivative of f in each
    listed constant (one function per constant index)."""

    f: Callable
    jy: Callable
    fk: dict


@lru_cache(maxsize=256)
def _compiled(args: tuple, exprs: tuple, n_states: int, k_indices: tuple) -> Compiled:
    ys = args[:n_states]
    ks = args[len(args) - _n_constants(args) :]
    jy = symbolic_jacobian(list(exprs), ys)
    fk = {i: sp.lambdify(args, [sp.diff(e, ks[i]) for e in exprs], "math", cse=True) for i in k_indices}
    return Compiled(sp.lambdify(args, list(exprs), "math", cse=True), sp.lambdify(args, jy, "math", cse=True), fk)


@lru_cache(maxsize=64)
def _segment_module(args: tuple, exprs: tuple, n_states: int, groups: tuple):
    """The generated module of one combination's field for its variational equations
    (``segment_code``), from the same expressions as ``_compiled``'s: f, its Jacobian, and
    d f / d μ summed over each group of constant indices (one group per parameter)."""
    from analog.analysis.continuation.segment_code import segment_module

    ys = args[:n_states]
    ks = args[len(args) - _n_constants(args) :]
    derivatives = [[sp.Add(*[sp.diff(e, ks[i]) for i in g]) for e in exprs] for g in groups]
    return segment_module(args, n_states, list(exprs), symbolic_jacobian(list(exprs), ys), derivatives)


def _n_constants(args: tuple) -> int:
    return sum(1 for a in args if a.name.startswith("k_"))


@lru_cache(maxsize=64)
def _tensors(args: tuple, exprs: tuple, n_states: int) -> tuple[Callable, Callable]:
    """Second and third derivatives of the rates in the states (for the first Lyapunov
    coefficient): functions of the arguments giving nested lists [i][j][k] and [i][j][k][l]."""
    ys = args[:n_states]
    second = [[[sp.diff(e, a, b) for b in ys] for a in ys] for e in exprs]
    third = [[[[sp.diff(d2, c) for c in ys] for d2 in row] for row in plane] for plane in second]
    return sp.lambdify(args, second, "math", cse=True), sp.lambdify(args, third, "math", cse=True)


class Family:
    """The circuit's field as a function of its states and of the parameters ``names``
    (``<element>__<field>``, see ``circuit.parameters``), inputs frozen at ``t_s`` (s).

    ``values`` gives each parameter's starting value (default: the circuit's own). Raises
    ParameterError for a name the circuit does not have or does not use."""

    def __init__(
        self,
        circuit: Circuit,
        names: Sequence[str],
        t_s: float = 0.0,
        values: Sequence[float] | None = None,
        flags: Sequence[str] = ("param", "param2"),
    ):
        self.names = tuple(names)
        if len(set(self.names)) != len(self.names):
            raise ParameterError(f"{flags[1]}: the same parameter as {flags[0]} ({self.names[0]})")
        labels = [label_of(circuit, n, flag) for n, flag in zip(self.names, flags)]
        start = [value_of(circuit, n, t_s) for n in self.names] if values is None else list(values)
        for n, v in zip(self.names, start):
            circuit = with_value(circuit, n, v)  # inputs over time become constants: validated here
        self.circuit = circuit
        self.t_s = float(t_s)
        self.ode: CircuitOde = assemble(circuit)
        s = circuit.symbols_and_laws[0]
        self.indices = [tuple(i for i, lab in enumerate(s.constant_labels) if lab == label) for label in labels]
        self.k0 = np.array(self.ode.constants, float)
        self.u0 = [float(p(self.t_s)) for p in self.ode.inputs]
        self.n = len(self.ode.state_names)
        self.start = tuple(float(v) for v in start)
        self.switch_index = list(self.ode.switch_index)
        self._by_combination: dict = {}
        # a parameter that moves x_open moves the switching surface as well as the laws
        self._x_open_param = {
            j: i
            for i, label in enumerate(labels)
            for j, v in enumerate(self.ode.valve_names)
            if label == f"{v}.x_open_mm"
        }

    @property
    def state_names(self) -> list[str]:
        """The states' names (``p(node)`` kPa, ``x(valve)`` mm)."""
        return self.ode.state_names

    @property
    def valve_names(self) -> list[str]:
        """The valves, in the order of a branch combination."""
        return self.ode.valve_names

    def k(self, params: Sequence[float]) -> list[float]:
        """The constants with the parameters set to ``params``."""
        k = self.k0.copy()
        for idx, v in zip(self.indices, params):
            k[list(idx)] = v
        return k.tolist()

    def x_open(self, params: Sequence[float]) -> list[float]:
        """Each valve's x_open (mm) at ``params``."""
        xo = list(self.ode.x_open_mm)
        for j, i in self._x_open_param.items():
            xo[j] = float(params[i])
        return xo

    def _functions(self, branches: Sequence[str]) -> Compiled:
        key = tuple(branches)
        if key not in self._by_combination:
            exprs = tuple(self.ode.expressions(branches))
            ks = tuple(sorted({i for idx in self.indices for i in idx}))
            self._by_combination[key] = _compiled(self.ode._args, exprs, self.n, ks)
        return self._by_combination[key]

    def rates(self, branches: Sequence[str], y: StateVector, params: Sequence[float]) -> np.ndarray:
        """dy/dt on ``branches`` (kPa/s, mm/s); NaN where the laws are not defined."""
        try:
            return np.array(self._functions(branches).f(*y, *self.u0, *self.k(params)), float)
        except (OverflowError, ZeroDivisionError, ValueError):
            return np.full(self.n, math.nan)

    def jacobian(self, branches: Sequence[str], y: StateVector, params: Sequence[float]) -> np.ndarray:
        """d rates / d y on ``branches`` (1/s and mixed units), analytic."""
        try:
            return np.array(self._functions(branches).jy(*y, *self.u0, *self.k(params)), float)
        except (OverflowError, ZeroDivisionError, ValueError):
            return np.full((self.n, self.n), math.nan)

    def parameter_derivative(
        self, branches: Sequence[str], y: StateVector, params: Sequence[float], which: int = 0
    ) -> np.ndarray:
        """d rates / d parameter ``which`` (summed over the constants it sets), analytic."""
        c = self._functions(branches)
        args = (*y, *self.u0, *self.k(params))
        try:
            return np.sum([np.array(c.fk[i](*args), float) for i in self.indices[which]], axis=0)
        except (OverflowError, ZeroDivisionError, ValueError):
            return np.full(self.n, math.nan)

    def field_at(self, branches: Sequence[str], params: Sequence[float]) -> tuple[Callable, Callable, Callable]:
        """(f, f_y, f_λ) as functions of the state alone on ``branches`` at fixed ``params``:
        the rates, their Jacobian and their derivative in each parameter (n x p), for an
        integration's inner loop (the constants are bound once). Math errors raise
        ArithmeticError or ValueError."""
        c = self._functions(branches)
        const = (*self.u0, *self.k(params))
        groups = [list(idx) for idx in self.indices]

        def f(y):
            return np.array(c.f(*y, *const), float)

        def fy(y):
            return np.array(c.jy(*y, *const), float)

        def fmu(y):
            args = (*y, *const)
            return np.column_stack([np.sum([c.fk[i](*args) for i in g], axis=0) for g in groups])

        return f, fy, fmu

    def segment_module(self, branches: Sequence[str]):
        """The compiled field of ``branches`` for the variational equations (``segment_code``:
        its ``parts``, which ``segment_kernel.integrate`` takes with ``constants(params)``);
        None when the laws cannot be printed as numba code (a function the printer has no
        text for), where the caller integrates ``field_at`` instead."""
        from analog.analysis.continuation.segment_code import SegmentCodeError

        key = ("segment", tuple(branches))
        if key not in self._by_combination:
            try:
                self._by_combination[key] = _segment_module(
                    self.ode._args, tuple(self.ode.expressions(branches)), self.n, tuple(self.indices)
                )
            except SegmentCodeError:
                self._by_combination[key] = None
        return self._by_combination[key]

    def constants(self, params: Sequence[float]) -> np.ndarray:
        """The arguments after the states at ``params``: the inputs frozen at t_s, then the
        constants (as ``field_at`` binds them)."""
        return np.array([*self.u0, *self.k(params)], float)

    def derivative_tensors(
        self, branches: Sequence[str], y: StateVector, params: Sequence[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Second (n x n x n) and third (n x n x n x n) derivatives of the rates in the states:
        exact (sympy) up to ``EXACT_TENSOR_STATES`` states; beyond, central differences of
        the exact Jacobian (second: error ~1e-10 relative; third: ~1e-7), since sympy's third
        derivatives of a many-valve circuit take minutes."""
        if self.n > EXACT_TENSOR_STATES:
            return self._difference_tensors(branches, np.asarray(y, float), params)
        key = ("tensors", tuple(branches))
        if key not in self._by_combination:
            self._by_combination[key] = _tensors(self.ode._args, tuple(self.ode.expressions(branches)), self.n)
        second, third = self._by_combination[key]
        args = (*y, *self.u0, *self.k(params))
        return np.array(second(*args), float), np.array(third(*args), float)

    def _difference_tensors(self, branches, y: np.ndarray, params) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        h = 1e-4 * (1.0 + np.abs(y))
        second = np.empty((n, n, n))
        third = np.empty((n, n, n, n))

        def jac(v):
            return self.jacobian(branches, v, params)

        j0 = jac(y)
        for k in range(n):
            ek = np.zeros(n)
            ek[k] = h[k]
            jp, jm = jac(y + ek), jac(y - ek)
            second[:, :, k] = (jp - jm) / (2 * h[k])
            third[:, :, k, k] = (jp - 2 * j0 + jm) / h[k] ** 2
            for m in range(k + 1, n):
                em = np.zeros(n)
                em[m] = h[m]
                mixed = (jac(y + ek + em) - jac(y + ek - em) - jac(y - ek + em) + jac(y - ek - em)) / (4 * h[k] * h[m])
                third[:, :, k, m] = third[:, :, m, k] = mixed
        return second, third

    def branch_of(self, y: StateVector, params: Sequence[float]) -> tuple[str, ...]:
        """The branch combination a state lies on: open where the dome is above x_open."""
        return tuple(ph.OPEN if y[k] > xo else ph.CLOSED for k, xo in zip(self.switch_index, self.x_open(params)))

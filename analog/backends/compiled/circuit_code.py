"""A circuit structure's compiled code: its generated functions bound to the integrators that are
compiled once for every circuit.

The integrators of ``kernel.py`` take the circuit's ``rhs``, ``dp_step``, ``jac``, ``rodas_step``
and ``derived`` as arguments (numba first-class functions of the signatures ``kernel.RHS``,
``STEP``, ``JAC``, ``RODAS``, ``DERIVED``), so their machine code is the same for every circuit:
each entry point is compiled for ``kernel.SIGNATURES`` on its first use (or loaded from numba's
cache) and no other signature is ever compiled. They are compiled from a copy of ``kernel.py``
in the cache folder named by the hash of its text (``shared_kernel``): numba keeps their machine
code there beside the circuits' own, and a changed kernel is a new module, never stale machine
code.

``CircuitCode`` is what the back end's callers hold as ``Prepared.module``: ``rhs``, ``jac``,
``derived``, the Dormand-Prince step ``step`` and the Rodas4 step ``rodas`` of the generated module, and ``integrate``,
``integrate_stiff``, ``batch``, ``basin_batch`` called with the kernel's arguments alone (the
circuit's functions put first: each as its machine-code address, ``_Address``, but ``derived``,
which stays a dispatcher).

Every compile, the entry points' and the circuit's functions', is done here before the call and
on the kernel thread (``interrupt.on_kernel_thread``), so that the call itself, which runs on the
main thread, never compiles there: a compile has no step to stop at, and a Ctrl-C must be able to
leave it behind and end the process (``interrupt.compile_abandoned``).
"""

from __future__ import annotations

import hashlib
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
from numba import types

from analog.backends.atomic import write_atomic
from analog.backends.compiled import kernel
from analog.backends.compiled.interrupt import on_kernel_thread
from analog.backends.compiled import run_cache
from analog.backends.compiled.run_cache import LOADED, cache_dir, import_generated

if TYPE_CHECKING:
    from numba.core.types import FunctionType

_LOCK = threading.Lock()
#: (kernel module name, entry point) compiled for its signature, compiling then turned off
_READY: set[tuple[str, str]] = set()
#: generated module name -> its CircuitCode (``circuit_code``)
_CODES: dict[str, CircuitCode] = {}


def kernel_name(source: str, records_source: str, numba_version: str) -> str:
    """The kernel copy's module name: the hash of its text, of ``records.py`` (whose status codes
    numba folds into the machine code) and of numba's version."""
    text = "\0".join((source, records_source, numba_version))
    return "softvalve_kernel_" + hashlib.sha256(text.encode()).hexdigest()[:20]


def shared_kernel():
    """The imported copy of ``kernel.py`` in the cache folder, named by ``kernel_name`` (written
    if new): its machine code lives in the cache folder, and a changed kernel is a new module."""
    import numba

    from analog.backends.compiled import records

    source = Path(kernel.__file__).read_text()
    name = kernel_name(source, Path(records.__file__).read_text(), numba.__version__)
    if name in LOADED:
        return LOADED[name]
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, source)
    return import_generated(name, path)


def entry(module, name: str):
    """The entry point ``name`` of the kernel copy ``module``, compiled (or loaded from the cache)
    for ``kernel.SIGNATURES[name]`` on first use; compiling is then turned off, so that a call
    with the circuit's functions (addresses, or a dispatcher converted to the signature's function
    type) never compiles a version specialised to one circuit."""
    fn = getattr(module, name)
    key = (module.__name__, name)
    if key not in _READY:
        on_kernel_thread(lambda control: _compile_entry(fn, key))
    return fn


def _compile_entry(fn, key: tuple[str, str]) -> None:
    with _LOCK:
        if key not in _READY:
            fn.compile(kernel.SIGNATURES[key[1]])
            fn.disable_compile()
            _READY.add(key)


def _compiled_functions(functions: tuple, name: str) -> None:
    """The circuit's ``functions`` compiled (or loaded from the cache) for the function types of
    entry point ``name``, as numba would on first passing them, but on the kernel thread."""
    # the leading argument types of an entry point are its circuit functions' FunctionTypes
    types_ = cast("tuple[FunctionType, ...]", kernel.SIGNATURES[name][: len(functions)])
    todo = [(f, t.signature) for f, t in zip(functions, types_) if tuple(t.signature.args) not in f.overloads]
    if todo:
        on_kernel_thread(lambda control: _compile(todo))


def _compile(todo: list) -> None:
    """Compile (or load) each (dispatcher, signature) of ``todo``; a generated Rodas4 step among
    others in a helper process meanwhile (``helper_compile``), then loaded from the cache. The
    helper starts at once for a module whose source this process wrote (``run_cache.WRITTEN``:
    nothing of it is in the cache, unless a process that wrote it at the same moment compiled it
    first, when the helper is stopped), else only once the first of the others was compiled
    rather than loaded: a new process on a structure in the cache loads all of them in
    milliseconds, and a helper's start would only make it wait."""
    from analog.backends.compiled import helper_compile

    function, signature = helper_compile.HELPED
    helped = [(f, sig) for f, sig in todo if f.__name__ == function and f.__module__.startswith("softvalve_circuit_")]
    # the smallest first (the constants' subexpressions): it decides soonest whether to start a helper
    others = sorted((pair for pair in todo if pair not in helped), key=lambda pair: pair[0].__name__ != "derived")
    helper = None
    try:
        module = sys.modules[helped[0][0].__module__] if helped else None
        # the helper's own start (Python, numba, its first cache load) is most of its time:
        # started before the first compile here, it is ready about that compile sooner
        early = module is not None and module.__name__ in run_cache.WRITTEN
        if early and helper_compile.worth_it(len(others)):
            helper = helper_compile.start(module, function, signature)
        for k, (f, sig) in enumerate(others):
            misses = sum(f.stats.cache_misses.values())  # a Counter by signature, updated in place
            f.get_compile_result(sig)
            compiled = sum(f.stats.cache_misses.values()) > misses
            if k == 0 and early and helper is not None and not compiled:
                # another process compiled this new module first (its functions are in the
                # cache now): the helper would only be waited for
                helper.stop()
                helper = None
            if k == 0 and not early and helped and compiled and helper_compile.worth_it(len(others)):
                helper = helper_compile.start(module, function, signature)
        if helper is not None:
            helper.finish()
        for f, sig in helped:  # from the cache a helper wrote, or compiled here
            f.get_compile_result(sig)
    finally:
        if helper is not None:
            helper.stop()


class _Address(types.WrapperAddressProtocol):
    """A compiled circuit function's machine code for one function type, as an entry point takes
    it: numba reads ``__wrapper_address__`` and calls through it. Passed a dispatcher instead,
    numba looks up its compile result and its wrapper's address on every call: a call of
    ``integrate_stiff`` takes 94 us less with addresses, for 1 us of model time (77 against 171
    us) and for the 30 s oscillator alike (``docs/benchmarks/call_addresses.md``, 21 rounds).

    The call then goes through numba's C wrapper of the function, which prints an exception
    raised inside it as "ignored" and goes on; a dispatcher's native call would pass it on. So
    only functions that cannot raise are passed this way (``_ADDRESSED``): the generated field,
    steps and Jacobian and the stand-ins are compiled without reference counts (they make no
    array) and with IEEE arithmetic, and have no ``raise``; ``derived`` makes an array (a
    MemoryError is possible) and stays a dispatcher."""

    def __init__(self, dispatcher, signature) -> None:
        result = dispatcher.get_compile_result(signature)
        returned = types.unliteral(result.signature.return_type)
        if tuple(result.signature.args) != tuple(signature.args) or returned != signature.return_type:
            raise TypeError(f"{dispatcher.__name__} is compiled as {result.signature}, not {signature}")
        self._result = result  # holds the library, which keeps the machine code alive
        self._signature = signature
        self._address = result.library.get_pointer_to_function(result.fndesc.llvm_cfunc_wrapper_name)

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self):
        return self._signature


#: the circuit functions passed as ``_Address`` (by their names in the generated module and the kernel)
_ADDRESSED = frozenset({"rhs", "dp_step", "jac", "rodas_step", "standin_jac", "standin_rodas"})
#: (entry point name, the circuit's functions) -> what ``_call`` passes for them, made once they
#: are compiled: keyed by the dispatchers (hashed by identity), so that a call hashes no numba type
_PASSED: dict[tuple, tuple] = {}


def _addresses(functions: tuple, name: str) -> tuple:
    """The circuit's ``functions`` (compiled for entry point ``name``), those of ``_ADDRESSED`` as
    ``_Address`` objects, the others as they are."""
    types_ = cast("tuple[FunctionType, ...]", kernel.SIGNATURES[name][: len(functions)])
    return tuple(_Address(f, t.signature) if f.__name__ in _ADDRESSED else f for f, t in zip(functions, types_))


def _call(module, name: str, functions: tuple, args: tuple):
    """``name`` of the kernel copy on the circuit's ``functions`` and ``args``, each array argument
    made the C-contiguous array of the dtype its signature names (the same object when it is one
    already, so that output arrays and the stop flag stay the caller's)."""
    sig = kernel.SIGNATURES[name][len(functions) :]
    fixed = [
        np.ascontiguousarray(a, dtype=t.dtype.name) if isinstance(t, types.Array) else a for a, t in zip(args, sig)
    ]
    key = (name, *functions)
    passed = _PASSED.get(key)
    if passed is None:  # the first call on these functions: compile (or load) them, then keep their addresses
        _compiled_functions(functions, name)
        passed = _PASSED[key] = _addresses(functions, name)
    return entry(module, name)(*passed, *fixed)


def _functions_of(code, name: str, standin: bool = False) -> tuple:
    """The circuit's functions that entry point ``name`` takes first, in its order; with
    ``standin``, the kernel's stand-ins in place of its ``jac`` and ``rodas`` (an auto run
    before they are compiled: ``kernel.AUTO_STANDIN``)."""
    if name == "integrate":
        return (code.rhs, code.step, code.derived)
    if standin:
        return (
            code.rhs,
            code.step,
            entry(code.kernel, "standin_jac"),
            entry(code.kernel, "standin_rodas"),
            code.derived,
        )
    return (code.rhs, code.step, code.jac, code.rodas, code.derived)


def circuit_code(generated) -> CircuitCode:
    """The ``CircuitCode`` of a generated module, made once per process (it reads and hashes
    the kernel's text to find the shared integrators)."""
    code = _CODES.get(generated.__name__)
    if code is None or code.generated is not generated:
        code = _CODES[generated.__name__] = CircuitCode(generated)
    return code


class CircuitCode:
    """One circuit structure's generated ``rhs``, ``jac`` and ``derived`` (its module:
    ``generated``), with the shared integrators called on them."""

    def __init__(self, generated) -> None:
        self.generated = generated
        self.__name__ = generated.__name__  # the generated module's name (``run_cache`` keeps it)
        self.rhs, self.jac, self.derived = generated.rhs, generated.jac, generated.derived
        self.step = generated.dp_step  # one Dormand-Prince step on scalars (``kernel.STEP``)
        self.rodas = generated.rodas_step  # one Rodas4 step on scalars (``kernel.RODAS``)
        self.kernel = shared_kernel()

    def ready(self, name: str, standin: bool = False) -> None:
        """Entry point ``name`` (``batch``, ``basin_batch``, ...) and the circuit's functions it
        takes (``standin``: the stand-ins for ``jac`` and ``rodas``) compiled now (or loaded from
        the cache), on the kernel thread: before worker threads call it, so that none of them
        compiles."""
        _compiled_functions(_functions_of(self, name, standin), name)
        entry(self.kernel, name)

    def rodas4_compiled(self) -> bool:
        """Whether this circuit's ``jac`` and ``rodas`` are compiled (or loaded) in this process.
        Until they are, an auto run is first tried on stand-ins (``kernel.AUTO_STANDIN``): most
        never need Rodas4, and a new structure then compiles only its field and its
        Dormand-Prince step."""
        pairs = ((self.jac, kernel.JAC), (self.rodas, kernel.RODAS))
        return all(tuple(t.signature.args) in f.overloads for f, t in pairs)

    def integrate(self, *args):
        """``kernel.integrate`` on this circuit (Dormand-Prince): its arguments after the functions."""
        return _call(self.kernel, "integrate", _functions_of(self, "integrate"), args)

    def integrate_stiff(self, *args):
        """``kernel.integrate_stiff`` on this circuit (a Rosenbrock method, or auto: its last
        argument ``kernel.AUTO``). An auto run before this circuit's ``jac`` and ``rodas`` are
        compiled runs on stand-ins and, only should it reach a Rodas4 probe, again from its
        start with them (the same run as with them from the start: it is deterministic)."""
        if args[-1] == kernel.AUTO and not self.rodas4_compiled():
            lazy = _call(
                self.kernel,
                "integrate_stiff",
                _functions_of(self, "integrate_stiff", standin=True),
                (*args[:-1], kernel.AUTO_STANDIN),
            )
            if lazy[3] != kernel.NEEDS_RODAS4:
                return lazy
        return _call(self.kernel, "integrate_stiff", _functions_of(self, "integrate_stiff"), args)

    def batch(self, *args, standin: bool = False):
        """``kernel.batch`` on this circuit: many points, metrics included, on all cores
        (``standin``: on the stand-ins for ``jac`` and ``rodas``, with method -1; ``batch.py``)."""
        return _call(self.kernel, "batch", _functions_of(self, "batch", standin), args)

    def basin_batch(self, *args):
        """``kernel.basin_batch`` on this circuit: many points run until they settle."""
        return _call(self.kernel, "basin_batch", _functions_of(self, "basin_batch"), args)

    # the integrators' parts, for the tests that check them as a library's
    def field(self, *args):
        """``kernel.field``: the circuit's field with the inputs at t."""
        return _call(self.kernel, "field", (self.rhs,), args)

    def _rstep(self, scheme, code, t, y, h, f0, T, ut, uv, un, u, kk, J, W, piv, S, ynew, fnew, err, C):
        """``kernel._rstep``: one Rosenbrock step, its scratch (J, W, piv, S and the inputs at the
        stages' times, made here) passed as the kernel's one tuple."""
        work = (J, W, piv, S, np.empty((7, len(un))))
        args = (scheme, code, t, y, h, f0, T, ut, uv, un, u, kk, work, ynew, fnew, err, C)
        return _call(self.kernel, "_rstep", (self.rhs, self.jac, self.rodas), args)

    def _rodas_step(self, *args):
        """``kernel._rodas_step``: one Rodas4 step on arrays (the generated ``rodas`` is tested against it)."""
        return _call(self.kernel, "_rodas_step", (self.rhs, self.jac), args)

    def _poly_dense(self, *args):
        """``kernel._poly_dense``: a Rosenbrock step's continuous extension."""
        return self.kernel._poly_dense(*args)

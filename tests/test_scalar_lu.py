"""The Rodas4 steps' LU and solve on scalars: one module per state count, shared by every
circuit structure of that count, the same numbers as the kernel's LU on arrays."""

from __future__ import annotations

import numpy as np
import pytest

from analog.backends.compiled import kernel, scalar_lu
from analog.backends.compiled.backend import prepare
from analog.circuit import single_valve_circuit
from analog.scenes.scene import load_scene
from compare import cases as cs


@pytest.mark.compiled
@pytest.mark.parametrize("n", range(1, kernel.RODAS_SCALAR_STATES + 1))
def test_the_scalar_lu_solves_as_the_kernels_lu_to_the_bit(n):
    # random W, scaled so that many columns need a row swap; the same pivots, factors and
    # solutions as kernel._lu and _lusolve on arrays
    module = scalar_lu.lu_module(n)
    rng = np.random.default_rng(n)
    swaps = 0
    for _ in range(200):
        W = rng.normal(size=(n, n)) * rng.uniform(0.01, 100.0, size=(n, 1))
        b = rng.normal(size=n)
        ok, w, p = module.rodas_lu(tuple(W.ravel()))
        x = module.rodas_solve(tuple(b), w, p)
        Wa, piv, xa = W.copy(), np.zeros(n, np.int64), b.copy()
        assert ok == kernel._lu(Wa, piv)
        kernel._lusolve(Wa, piv, xa)
        assert np.array_equal(np.array(w).reshape(n, n), Wa)
        assert np.array_equal(np.array(p), piv)
        assert np.array_equal(np.array(x), xa)
        swaps += int(np.any(piv != np.arange(n)))
    assert swaps > 0 or n == 1


@pytest.mark.compiled
def test_a_singular_w_is_reported():
    module = scalar_lu.lu_module(3)
    ok, _, _ = module.rodas_lu((1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0))
    assert not ok


@pytest.mark.compiled
def test_structures_of_one_state_count_share_one_lu_module():
    # the valve (2 states) and the pinch-damping scene share nothing else
    valve = prepare(single_valve_circuit(cs.oscillator(30.0).system, cs.oscillator(30.0).start))
    other = prepare(load_scene("pinch-damping").circuit)
    assert len(valve.ode.y0) == len(other.ode.y0) == 2, "the scene's state count changed: pick another"
    assert valve.module.generated is not other.module.generated
    shared = scalar_lu.lu_module(2)
    for p in (valve, other):
        assert p.module.generated.rodas_lu is shared.rodas_lu
        assert p.module.generated.rodas_solve is shared.rodas_solve


def test_a_generated_module_naming_another_lu_text_is_refused():
    # a generated module is keyed by the code that wrote it; should one from another text be
    # reached anyway, it is an import error (the cache entry is stale), not another LU
    with pytest.raises(ImportError, match="stale"):
        scalar_lu.lu_functions(2, "softvalve_lu2_0000000000000000")


def test_the_lu_module_is_named_by_its_state_count_and_text(monkeypatch):
    names = {scalar_lu.lu_name(n) for n in range(1, 7)}
    assert len(names) == 6 and all(name.startswith(f"softvalve_lu{n}_") for n, name in zip(range(1, 7), sorted(names)))
    # another text (a change to the generator) is another module, never the old machine code
    before = scalar_lu.lu_name(3)
    text = scalar_lu.lu_source(3)
    monkeypatch.setattr(scalar_lu, "lu_source", lambda n: text + "# changed\n")
    assert scalar_lu.lu_name(3) != before and scalar_lu.lu_name(3).startswith("softvalve_lu3_")

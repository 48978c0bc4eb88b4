"""The solver presets: measured, ordered, and still within the error they state."""

from __future__ import annotations

import json
import math

import pytest

from analog.cli.main import main
from analog.model.params import ParameterError
from analog.backends.presets import presets, solver_preset
from compare import cases as cs
from compare.errors import errors, headline
from compare.reference import reference
from compare.work_precision.grid import Config
from compare.work_precision.measure import run_once

NAMES = ("fast", "balanced", "accurate")
BACKENDS = ("spice", "scipy", "compiled")


@pytest.fixture(scope="module")
def oscillator():
    case = cs.oscillator()  # the case the presets were measured on
    return case, reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)


def test_presets_are_named_ordered_and_measured():
    known = presets()
    assert tuple(known) == NAMES
    stated = [known[n].stated_error for n in NAMES]
    assert stated == sorted(stated, reverse=True) and len(set(stated)) == 3
    for p in known.values():
        assert set(p.entries) == set(BACKENDS), f"{p.name}: a back end has no settings"
        for e in p.entries.values():
            for value in (e.error, e.wall_s):
                assert math.isfinite(value) and value > 0, f"{p.name}: a measured figure is missing"
        assert max(e.error for e in p.entries.values()) <= p.stated_error


def test_unknown_preset_names_the_known_ones():
    with pytest.raises(ParameterError, match="balanced"):
        solver_preset("turbo")


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("backend", BACKENDS)
def test_preset_meets_its_stated_error(oscillator, name, backend):
    """Re-measured against the reference: the worst of period and peak errors."""
    case, ref = oscillator
    p = solver_preset(name)
    cfg = Config(backend, name, 0.0, **{backend: p.settings[backend]})
    r = run_once(cfg, case)
    e = headline(errors(r, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s), ref.features.mode)
    assert e <= p.stated_error, f"{name}/{backend}: error {e:.3g} > stated {p.stated_error:g}"


@pytest.mark.spice
def test_cli_simulate_uses_the_preset(tmp_path, capsys):
    """``analog simulate --preset balanced`` runs the preset's ngspice settings (seen in the
    netlist it ran) and reports the oscillation."""
    out = tmp_path / "run"
    rc = main(
        ["simulate", "--preset", "balanced", "--backend", "spice", "--duration", "5", "--json", "--out", str(out)]
    )
    assert rc == 0
    (row,) = json.loads(capsys.readouterr().out)["runs"]
    assert row["mode"] == "oscillation"
    netlist = (out / "netlist.cir").read_text()
    s = solver_preset("balanced").settings["spice"]
    assert f"reltol={s.reltol!r}" in netlist and f"method={s.method}" in netlist


def test_preset_figures_are_the_committed_study_results():
    # The figures in analog/backends/presets.py must be the ones the study wrote, not typed in:
    # compare/results/presets.csv is what `python -m compare.work_precision` produced.
    import csv
    from pathlib import Path

    with open(Path(__file__).parent.parent / "compare" / "results" / "presets.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["preset"], r["backend"]) for r in rows} == {(n, b) for n in NAMES for b in BACKENDS}
    for r in rows:
        p = solver_preset(r["preset"])
        err, wall = p.entries[r["backend"]].error, p.entries[r["backend"]].wall_s
        assert err == pytest.approx(float(r["err_headline"]), rel=5e-3), r
        assert wall == pytest.approx(float(r["wall_s"]), rel=1e-2), r
        assert float(r["stated_error"]) == p.stated_error and r["meets"] == "True"

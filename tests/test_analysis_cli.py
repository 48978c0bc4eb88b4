"""``analog analyze`` and ``analog figures`` from the command line (in-process)."""

import json

import pytest

from analog.analysis.fitting import EXAMPLE_CSV, fit_open_conductance, load_csv
from analog.analysis.stability import regulation_damping
from analog.cli.main import main
from analog.studies.figures import FIGURES
from analog.model.params import ValveSystem, preset


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_stability_json_reports_b_min(capsys):
    out = run_json(capsys, ["analyze", "stability", "--model", "initial", "--psi", "10", "--qin", "15", "--json"])
    expected = regulation_damping(ValveSystem(preset("initial", psi_per_mm=10.0), 15.0)).b_min
    assert out["b_min"] == pytest.approx(expected, rel=1e-12)
    assert out["b_min"] == pytest.approx(1230.0, rel=0.015)  # the paper's value, see test_analysis_paper


def test_bifurcation_json_reports_the_fold_of_cycles(capsys):
    out = run_json(
        capsys, ["analyze", "bifurcation", "--model", "modified", "--qin", "15", "--param", "damping", "--json"]
    )
    assert out["hopf"] == []  # the equilibrium never loses stability
    assert len(out["lpc"]) == 1 and out["lpc"][0] == pytest.approx(220.0, rel=0.05)


@pytest.mark.compiled
def test_bifurcation_confirm_checks_each_value_by_compiled_transients(capsys):
    # b = 20: a stable cycle and the stable regulation equilibrium coexist; b = 2000: past the
    # fold of cycles, only the equilibrium (the closed start must end there)
    out = run_json(
        capsys,
        [
            "analyze",
            "bifurcation",
            "--model",
            "modified",
            "--qin",
            "15",
            "--param",
            "damping",
            "--values",
            "20,2000",
            "--confirm",
            "--duration",
            "30",
            "--json",
        ],
    )
    low, high = out["transients"]
    assert low["expected"] == ["oscillation", "regulation"] and low["closed_start"] == "oscillation"
    assert low["period_rel_diff"] < 1e-5 and low["dp_max_rel_diff"] < 1e-4
    assert high["expected"] == ["regulation"] and high["closed_start"] == "regulation"
    assert all(t["agrees"] and t["equilibrium_start"] == "regulation" for t in out["transients"])
    assert max(t["dp_equilibrium_abs_diff_kpa"] for t in out["transients"]) < 1e-3


def test_confirm_backend_without_confirm_is_refused(capsys):
    assert main(["analyze", "bifurcation", "--confirm-backend", "scipy"]) == 2
    assert "--confirm-backend" in capsys.readouterr().err


def test_bifurcation_json_reports_the_hopf_point(capsys):
    out = run_json(
        capsys,
        [
            "analyze",
            "bifurcation",
            "--model",
            "initial",
            "--qin",
            "15",
            "--param",
            "damping",
            "--values",
            "100,1000,2000",
            "--no-cycles",
            "--json",
        ],
    )
    b_min = regulation_damping(ValveSystem(preset("initial"), 15.0)).b_min
    assert out["hopf"] == [pytest.approx(b_min, rel=1e-8)]
    assert out["hopf_details"][0]["kind"] == "supercritical"


def test_equilibria_text_and_out_folder(capsys, tmp_path):
    assert main(["analyze", "equilibria", "--model", "initial", "--qin", "20", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "3 equilibria" in text and "saddle" in text and "Q+_fold" in text
    payload = json.loads((tmp_path / "equilibria.json").read_text())
    assert [e["kind"] for e in payload["equilibria"]][1] == "saddle"
    assert (tmp_path / "equilibria.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fit_json_matches_the_api(capsys):
    out = run_json(capsys, ["analyze", "fit", "--model", "initial", "--json"])
    res = fit_open_conductance(preset("initial"), load_csv(EXAMPLE_CSV))
    assert out["values"] == pytest.approx(res.values, rel=1e-12)


def test_user_errors_exit_2(capsys):
    assert main(["analyze", "bifurcation", "--param", "nonsense", "--no-cycles"]) == 2
    assert "param" in capsys.readouterr().err
    assert main(["analyze", "stability", "--qin", "0"]) == 2


def test_figures_cover_the_issue_list_and_write_png(tmp_path, capsys):
    assert {"4b", "5", "6", "7", "8", "9", "12", "13", "14", "15", "16"} <= set(FIGURES)
    assert main(["figures", "--out", str(tmp_path), "--only", "4b,12"]) == 0
    for name in ("fig4b.png", "fig12.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["figures", "--out", str(tmp_path), "--only", "99"]) == 2


def test_transient_flags_the_analysis_does_not_use_are_refused(capsys):
    with pytest.raises(SystemExit) as stop:  # not offered at all: argparse refuses them in one line
        main(["analyze", "equilibria", "--tstep", "5", "--rtol", "0.5"])
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(err) == 1 and "unrecognized arguments: --tstep" in err[0] and "--rtol" in err[0]
    assert main(["analyze", "equilibria", "--duration", "5"]) == 2  # --duration only with --confirm

"""A run folder is complete and consistent or absent, and a bad --out is refused before the
run (exit 2, one line naming the path)."""

import json

import pytest

from analog.cli.main import main
from analog.model.params import ParameterError
from analog.results.files import check_out_folder, write_run_files


@pytest.mark.spice
def test_a_rerun_replaces_the_folder_without_stale_files(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", "--duration", "2", "--backend", "both", "--out", str(out)]) == 0
    assert (out / "netlist.cir").exists()
    assert main(["simulate", "--duration", "2", "--backend", "scipy", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["plot.png", "summary.json", "timeseries.csv"]
    assert [r["backend"] for r in json.loads((out / "summary.json").read_text())] == ["scipy"]
    assert [p.name for p in tmp_path.iterdir()] == ["run"]   # no temporary folder left behind


def test_a_folder_with_other_files_is_refused_before_the_run(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["simulate", "pinch-damping", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds other files (notes.txt)" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_an_unwritable_destination_is_refused_up_front(capsys):
    assert main(["simulate", "--duration", "600", "--out", "/sys/softvalve-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "/sys/softvalve-run" in err[0]


def test_a_failed_write_keeps_the_previous_run(tmp_path):
    out = tmp_path / "run"
    write_run_files(out, {"summary.json": "{}\n"})

    class Boom:   # not text, not bytes: writing it fails half way
        pass
    with pytest.raises(TypeError):
        write_run_files(out, {"timeseries.csv": "t\n", "summary.json": Boom()})
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert (out / "summary.json").read_text() == "{}\n"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    with pytest.raises(ParameterError, match="exists and is not a folder"):
        check_out_folder(out / "summary.json")


@pytest.mark.parametrize("argv", [
    ["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--duration", "1", "--out", "/sys/softvalve-x"],
    ["figures", "--out", "/sys/softvalve-x", "--only", "5"],
    ["analyze", "equilibria", "--out", "/sys/softvalve-x"],
])
def test_every_command_refuses_an_unwritable_out_up_front(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["analog: error: out: cannot write into /sys/softvalve-x (Operation not permitted)"]

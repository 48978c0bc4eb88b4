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
    assert [r["backend"] for r in json.loads((out / "summary.json").read_text())["runs"]] == ["scipy"]
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary folder left behind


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

    class Boom:  # not text, not bytes: writing it fails half way
        pass

    with pytest.raises(TypeError):
        write_run_files(out, {"timeseries.csv": "t\n", "summary.json": Boom()})
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert (out / "summary.json").read_text() == "{}\n"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    with pytest.raises(ParameterError, match="exists and is not a folder"):
        check_out_folder(out / "summary.json")


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--duration", "1", "--out", "/sys/softvalve-x"],
        ["figures", "--out", "/sys/softvalve-x", "--only", "5"],
        ["analyze", "equilibria", "--out", "/sys/softvalve-x"],
    ],
)
def test_every_command_refuses_an_unwritable_out_up_front(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["analog: error: out: cannot write into /sys/softvalve-x (Operation not permitted)"]


def test_the_one_json_rule_makes_every_non_finite_number_null():
    # one rule for every JSON the package writes: NaN and both infinities become null
    import numpy as np

    from analog.results.files import json_safe, to_json

    value = {
        "a": float("inf"),
        "b": -np.inf,
        "c": np.float64("nan"),
        "d": (1, np.int64(2)),
        "e": np.array([0.5]),
        "f": complex(1.0, float("-inf")),
        3: True,
    }
    assert json_safe(value) == {"a": None, "b": None, "c": None, "d": [1, 2], "e": [0.5], "f": [1.0, None], "3": True}
    assert json.loads(to_json(value)) == json_safe(value)


def test_the_atomic_writer_leaves_no_temporary_file_and_keeps_plain_permissions(tmp_path):
    import os
    import stat
    import threading

    from analog.backends.atomic import write_atomic

    path = tmp_path / "f.txt"
    # several threads writing one path: each through its own temporary file, one of them wins whole
    texts = [f"writer {i}\n" * 1000 for i in range(8)]
    threads = [threading.Thread(target=write_atomic, args=(path, t)) for t in texts]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert path.read_text() in texts
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    write_atomic(path, b"\x00bytes")
    assert path.read_bytes() == b"\x00bytes"

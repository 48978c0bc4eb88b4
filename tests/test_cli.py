"""The command line as a user runs it: tables, JSON, output files, netlists and clear errors."""

import csv
import json
import subprocess
import sys

import pytest

from analog.cli.main import main

KEYS = {"backend", "status", "mode", "period_s", "dp_max_kpa", "dp_min_kpa", "dp_final_kpa", "x_final_mm", "wall_s"}


def run_cli(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse rejects a flag value where it enters
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.spice
def test_simulate_both_writes_every_file(capsys, tmp_path):
    out_dir = tmp_path / "osc"
    code, out, err = run_cli(
        capsys,
        "simulate",
        "--model",
        "initial",
        "--qin",
        "4",
        "--damping",
        "20",
        "--duration",
        "6",
        "--backend",
        "both",
        "--out",
        str(out_dir),
    )
    assert code == 0, err
    header, spice_row, scipy_row = out.splitlines()[:3]
    assert "mode" in header and "period_s" in header and "wall_s" in header and "steps" in header
    assert spice_row.split()[:3] == ["spice", "ok", "oscillation"]
    assert scipy_row.split()[:3] == ["scipy", "ok", "oscillation"]
    with open(out_dir / "timeseries.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["backend"] for r in rows} == {"spice", "scipy"}
    assert set(rows[0]) == {"backend", "t_s", "dp_kpa", "x_mm", "q_out_slpm"}
    summary = json.loads((out_dir / "summary.json").read_text())
    assert [s["backend"] for s in summary["runs"]] == ["spice", "scipy"]  # the shape of --json and a scene's
    assert (out_dir / "plot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the netlist that ran is there, and plain ngspice runs it as it is
    ran = subprocess.run(["ngspice", "-b", str(out_dir / "netlist.cir")], capture_output=True, text=True, timeout=120)
    assert ran.returncode == 0 and "error" not in ran.stdout.lower()


@pytest.mark.spice
def test_json_has_the_promised_keys_and_coexistence_shows(capsys):
    code, out, _ = run_cli(
        capsys, "simulate", "--model", "modified", "--qin", "15", "--duration", "10", "--start", "closed", "--json"
    )
    assert code == 0
    rows = json.loads(out)["runs"]  # one shape for the single valve and a scene (docs/api.md)
    assert isinstance(rows, list) and len(rows) == 2 and all(KEYS <= set(r) for r in rows)
    assert [r["mode"] for r in rows] == ["oscillation", "oscillation"]
    code, out, _ = run_cli(
        capsys,
        "simulate",
        "--model",
        "modified",
        "--qin",
        "15",
        "--duration",
        "10",
        "--start",
        "equilibrium",
        "--backend",
        "scipy",
        "--json",
    )
    (row,) = json.loads(out)["runs"]  # the same shape with one back end: a list of one object
    assert row["mode"] == "regulation" and row["period_s"] is None


def test_netlist_command_prints_what_simulate_runs(capsys):
    code, out, _ = run_cli(capsys, "netlist", "--model", "modified", "--qin", "15", "--rho", "0.5", "--duration", "2")
    assert code == 0
    assert ".subckt valve_modified_vent inlet params:" in out and "rho=0.5" in out and out.endswith(".end\n")
    code, lib, _ = run_cli(capsys, "netlist", "--lib")
    assert ".subckt valve_initial" in lib and ".subckt valve_modified" in lib


@pytest.mark.parametrize(
    "argv, words",
    [
        (["simulate", "--rho", "2"], "--rho: must be in 0..1, got '2'"),
        (["simulate", "--damping", "0"], "--damping: must be > 0, got '0'"),
        (["simulate", "--set", "psi_per_mm=-1"], "psi_per_mm: must be > 0"),
        (["simulate", "--set", "nonsense=1"], "unknown valve parameter"),
        (["simulate", "--duration", "-5"], "--duration: must be > 0, got '-5'"),
        (["simulate", "--qin", "nan"], "--qin: expected a finite number"),
        (["simulate", "--model", "initial", "--qin", "4", "--start", "equilibrium"], "no stable open equilibrium"),
    ],
)
def test_user_errors_exit_2_with_a_message_naming_the_field(capsys, argv, words):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2
    assert words in err and "Traceback" not in err


def test_console_script_runs_as_installed():
    out = subprocess.run(
        [sys.executable, "-m", "analog.cli.main", "simulate", "--backend", "scipy", "--duration", "2", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["runs"][0]["backend"] == "scipy"

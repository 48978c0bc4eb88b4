"""Every netlist shipped in netlists/ runs in plain ngspice without an error line (the .meas
lines included: ngspice answers a vector it does not have with an Error but exit status 0)."""

import re
import subprocess
from pathlib import Path

import pytest

NETLISTS = sorted((Path(__file__).resolve().parent.parent / "netlists").rglob("*.cir"))


@pytest.mark.spice
@pytest.mark.parametrize("path", NETLISTS, ids=[p.name for p in NETLISTS])
def test_plain_ngspice_runs_it_without_an_error(path):
    out = subprocess.run(["ngspice", "-b", path.name], cwd=path.parent, capture_output=True, text=True, timeout=600)
    text = out.stdout + out.stderr
    bad = [ln for ln in text.splitlines() if re.search(r"\berror\b|no such vector|failed!", ln, re.I)]
    assert out.returncode == 0 and not bad, bad[:5]
    assert re.search(r"^\S+\s+=\s+\S+", text, re.M), "no .meas result printed"

"""Shared test helpers."""

import re
import subprocess
from pathlib import Path

import pytest

#: lines of ngspice's output that mean the deck did not run as written
_NGSPICE_TROUBLE = re.compile(r"\berror\b|no such vector|failed!|out of range", re.I)


def _run_in_plain_ngspice(netlist: Path) -> str:
    """Run ``netlist`` in plain ngspice batch mode (``-r``: a deck without .meas or .print
    simulates only when it has a raw file to write) and assert it ran clean; its output."""
    netlist = Path(netlist)
    proc = subprocess.run(["ngspice", "-b", "-r", "out.raw", netlist.name], cwd=netlist.parent, capture_output=True,
                          text=True, timeout=120)
    text = proc.stdout + proc.stderr
    bad = [ln for ln in text.splitlines() if _NGSPICE_TROUBLE.search(ln)]
    assert proc.returncode == 0 and not bad and "No. of Data Rows" in text, bad[:5] or text
    return text


@pytest.fixture
def plain_ngspice():
    """``plain_ngspice(path)``: the netlist at ``path`` runs clean in plain ngspice (asserted)."""
    return _run_in_plain_ngspice

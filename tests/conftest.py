"""Shared test helpers."""

import os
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
    proc = subprocess.run(
        ["ngspice", "-b", "-r", "out.raw", netlist.name],
        cwd=netlist.parent,
        capture_output=True,
        text=True,
        timeout=120,
    )
    text = proc.stdout + proc.stderr
    bad = [ln for ln in text.splitlines() if _NGSPICE_TROUBLE.search(ln)]
    assert proc.returncode == 0 and not bad and "No. of Data Rows" in text, bad[:5] or text
    return text


@pytest.fixture
def plain_ngspice():
    """``plain_ngspice(path)``: the netlist at ``path`` runs clean in plain ngspice (asserted)."""
    return _run_in_plain_ngspice


# ---------------------------------------------------------------- the quick tier
#: the markers of the tests that need ngspice or the compiled back end (pyproject's markers)
HEAVY_MARKERS = ("spice", "compiled")


def _quick_tier(config) -> bool:
    """True when the marker expression leaves out every test of ``HEAVY_MARKERS`` (``-m "not slow
    and not spice and not compiled"``, the README's quick tier)."""
    expr = config.getoption("markexpr", "") or ""
    return all(f"not {m}" in expr for m in HEAVY_MARKERS)


def pytest_configure(config):
    """In the quick tier, ngspice and the compiled back end are made unreachable, in this process
    and in every process a test starts: a test that needs them but lacks its marker fails
    there at once instead of quietly running for minutes (so the markers stay true)."""
    if not _quick_tier(config):
        return
    import tempfile

    blocked = Path(tempfile.mkdtemp(prefix="softvalve-quick-"))
    fake = blocked / "ngspice"
    fake.write_text("#!/bin/sh\necho 'ngspice is blocked in the quick tier (mark the test spice)' >&2\nexit 97\n")
    fake.chmod(0o755)
    os.environ["PATH"] = f"{blocked}{os.pathsep}{os.environ.get('PATH', '')}"
    os.environ["NGSPICE_LIBRARY_PATH"] = str(blocked / "libngspice-blocked-in-the-quick-tier.so")
    # a cache folder under a file: the compiled back end cannot write or load its code
    os.environ["SOFTVALVE_CACHE_DIR"] = str(fake / "compiled-blocked-in-the-quick-tier")
    os.environ.pop("XDG_CACHE_HOME", None)


def pytest_collection_modifyitems(config, items):
    """A test parametrized by ``backend`` takes that back end's marker (``spice``, ``compiled``)
    for the instances that run it, so its scipy instance stays in the quick tier."""
    for item in items:
        backend = getattr(item, "callspec", None) and item.callspec.params.get("backend")
        if backend in HEAVY_MARKERS:
            item.add_marker(getattr(pytest.mark, backend))

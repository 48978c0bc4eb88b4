"""The runnable examples of docs/api.md: each runs as a script, exits 0 and prints what the guide
says it prints; none writes into the repository."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
GUIDE = ROOT / "docs" / "api.md"

#: example -> lines its output must hold (regular expressions, as docs/api.md shows them)
EXPECTED = {
    "build_and_run.py": [
        rf"^{b} +oscillation: period 1\.19\d s, Delta p 1\.7 to 73\.4 kPa" for b in ("spice", "scipy", "compiled")
    ],
    "valve_metrics.py": [
        r"^v1: oscillation, \d+ cycles, period 0\.8\d s",
        r"^v2: oscillation, \d+ cycles, period 1\.9\d s",
        r"^act1 ends at \d+\.\d kPa, act2 at \d+\.\d kPa",
    ],
    "sweep.py": [
        r"^Q_in =  3\.0 SLPM: ok, oscillation, period 1\.5\d\d s",
        r"^Q_in =  8\.0 SLPM: ok, oscillation",
        r"^3 points, \{'ok': 3\}",
    ],
    "plot.py": [r"^wrote .*single_valve\.png$"],
    "continuation.py": [
        r"^Hopf point at Q_in = 15 SLPM: b = 1240\.0\d\d N s/mm, l1 = -1\.1\d\de-04 \(supercritical\)",
        r"^BT at Q_in = 24\.93\d\d SLPM",
        r"^BT at Q_in = 18\.38\d\d SLPM",
        r"^\d\d points of the Hopf curve on the regulation branch: largest relative difference "
        r"from Eq\. 35 \d\.\de-(0[7-9]|1\d)$",
    ],
    "pyspice_round_trip.py": [
        r"^PySpice: oscillation, period 1\.30\d s, Delta p max 73\.\d kPa, leak flow",
        r"^read back: FlowSource in, Chamber chamber, Valve valve, Tube leak$",
        r"^scipy on the deck read back: oscillation, period 1\.30\d s",
    ],
}


def test_every_example_is_tested_and_in_the_guide():
    found = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert found == sorted(EXPECTED)
    guide = GUIDE.read_text()
    assert [n for n in found if f"examples/{n}" not in guide] == []


#: the tools' own caches: other test workers write them (hypothesis's examples) while an example runs
TOOL_CACHES = {".git", "__pycache__", ".hypothesis"}


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if not TOOL_CACHES & set(p.parts)}


@pytest.mark.spice
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_runs_and_prints_what_the_guide_says(name, tmp_path):
    before = _tree(ROOT)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(tmp_path), "MPLBACKEND": "Agg"}
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / name)], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env
    )
    assert out.returncode == 0, out.stderr[-3000:]
    for pattern in EXPECTED[name]:
        assert re.search(pattern, out.stdout, re.M), f"{name}: no line matching {pattern!r} in:\n{out.stdout}"
    if name == "plot.py":
        png = Path(re.search(r"^wrote (.*)$", out.stdout, re.M).group(1))
        assert png.is_relative_to(tmp_path) and png.stat().st_size > 10_000
    assert _tree(ROOT) - before == set(), "the example wrote into the repository"

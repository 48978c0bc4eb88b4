"""The repository explains itself: no text refers to a tracker it does not contain."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: "issue" or "issues" followed by a number: a reference to this project's tracker; other
#: projects' issues are cited with their project's name on the same line (PySpice, ngspice)
TRACKER = re.compile(r"\bissues? ?\d+", re.IGNORECASE)
#: "the" and "issue" with one word between them or none: a tracker's text that a reader of
#: the repository cannot open
THE_ISSUE = re.compile(r"\bthe (\w+ )?issue\b", re.IGNORECASE)
OTHER_PROJECTS = ("pyspice", "ngspice", "numba", "scipy", "github")
SUFFIXES = {".py", ".md", ".toml", ".cir", ".lib", ".sh", ".csv"}


def test_no_file_refers_to_the_projects_tracker():
    found = []
    for path in ROOT.rglob("*"):
        if path.suffix not in SUFFIXES or any(part.startswith(".") for part in path.relative_to(ROOT).parts):
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            context = line.lower()
            if (TRACKER.search(line) or THE_ISSUE.search(line)) and not any(p in context for p in OTHER_PROJECTS):
                found.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:80]}")
    assert not found, "\n".join(found)

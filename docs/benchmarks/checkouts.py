"""What the benchmarks that compare this checkout with another one share: the command line
(``--base``, ``--rounds``, the output files), the environment that runs a checkout's own code,
and a checkout's commit."""

from __future__ import annotations

import argparse
import os
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def parser(doc: str, name: str, rounds: int) -> argparse.ArgumentParser:
    """The command line of benchmark ``name``: ``--base`` (required), ``--rounds``, and its
    JSON and Markdown outputs beside it."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--base", required=True, help="another checkout (a git worktree) to compare with")
    ap.add_argument("--rounds", type=int, default=rounds)
    ap.add_argument("--out-json", default=str(HERE / f"{name}.json"))
    ap.add_argument("--out-md", default=str(HERE / f"{name}.md"))
    return ap


def trees(base: str) -> dict[str, Path]:
    """This checkout and the base, by the names the reports use."""
    return {"this": ROOT, "base": Path(base).resolve()}


def env(tree: Path) -> dict:
    """The environment that runs ``tree``'s code (the editable install would run this one's)."""
    return dict(os.environ, PYTHONPATH=str(tree))


def commit(tree: Path) -> str:
    """The short commit a checkout is at."""
    return subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=tree, capture_output=True, text=True
    ).stdout.strip()

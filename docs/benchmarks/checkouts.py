"""What the benchmarks that compare this checkout with another one share: the command line
(``--base``, ``--rounds``, the output files), the environment that runs a checkout's own code,
a checkout's commit, the interleaved rounds and the report's head."""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import subprocess
import sys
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


def interleaved(trees: dict[str, Path], rounds: int, child) -> tuple[dict[str, list], list[float]]:
    """``child(tree)`` for each checkout in each of ``rounds`` rounds, the order swapped every
    round: (checkout name -> its results in round order, the 1-minute load before and after)."""
    res: dict[str, list] = {k: [] for k in trees}
    load = [os.getloadavg()[0]]
    for r in range(rounds):
        for k in list(trees) if r % 2 == 0 else list(trees)[::-1]:
            res[k].append(child(trees[k]))
    load.append(os.getloadavg()[0])
    return res, load


def report(script: str, argv, rounds: int, load: list[float], trees: dict[str, Path], rows: dict) -> dict:
    """The JSON report of a comparison: when, the command, the host, the two commits, ``rows``."""
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": f"python3 docs/benchmarks/{script}.py " + " ".join(argv or sys.argv[1:]),
        "nproc": os.cpu_count(),
        "rounds": rounds,
        "load_1min": load,
        "this": commit(trees["this"]),
        "base": commit(trees["base"]),
        "rows": rows,
    }


def compared(this_s: list[float], base_s: list[float]) -> dict:
    """One measure's seconds in each round, this checkout's and the base's: their medians (ms),
    the ratio of the medians, and the per-round ratios' median and range."""
    ratios = [a / b for a, b in zip(this_s, base_s)]
    this, base = statistics.median(this_s), statistics.median(base_s)
    return {
        "this_ms": 1e3 * this,
        "base_ms": 1e3 * base,
        "ratio_of_medians": this / base,
        "ratio": statistics.median(ratios),
        "ratio_range": [min(ratios), max(ratios)],
    }

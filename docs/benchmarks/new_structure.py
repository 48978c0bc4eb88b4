"""The first compiled run and the first compiled sweep of a circuit structure new to the cache, on
an installation whose integrators set-up has compiled (``python3 -m analog.cli.precompile``).

Each measurement is a new process on a cache folder of its own that holds the precompiled
integrators alone (the kernel copy and its machine code, copied with their times from the
installation's cache) and no circuit: every circuit is new there, and compiles its field
(``rhs``, ``jac``, ``derived``). The commands are the CLI's, timed from the outside (wall, and the
child's CPU from ``getrusage``); a simulate's own ``compile_s`` (numba's compiler lock: the
field's compile) comes from its ``--json``. Rounds interleave the cases, the order rotated each
round; medians. A case fails the run if its process fails or compiles an integrator (its
announcement names the integrators only on an installation that skipped the precompile).

    python3 -m analog.cli.precompile && python3 docs/benchmarks/new_structure.py --rounds 5
    python3 docs/benchmarks/new_structure.py --rounds 5 --base /tmp/base-tree   # beside another checkout
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
ANALOG = [sys.executable, "-m", "analog.cli.main"]

#: name -> (the command after ``analog``, what it shows)
CASES = {
    "single valve, auto (stays on Dormand-Prince)": (
        ["simulate", "--backend", "compiled", "--duration", "30", "--json"],
        "simulate",
    ),
    "stiff single valve, auto (Rodas4 compiled when the run reaches it)": (
        ["simulate", "--backend", "compiled", "--model", "modified", "--damping", "2", "--qin", "1"]
        + ["--duration", "30", "--json"],
        "simulate",
    ),
    "single valve, rodas4": (
        ["simulate", "--backend", "compiled", "--duration", "30", "--compiled-method", "rodas4", "--json"],
        "simulate",
    ),
    "sequencer scene (two valves, auto)": (["simulate", "sequencer", "--backend", "compiled", "--json"], "simulate"),
    # a scene sets its own solver: the built-in one with [solver.compiled] method = "rodas4" added
    "sequencer scene, rodas4": (["simulate", "{sequencer_rodas4}", "--backend", "compiled", "--json"], "simulate"),
    "first sweep, 2 points (modified model)": (
        [
            "sweep",
            "--model",
            "modified",
            "--duration",
            "30",
            "--grid",
            "qin=5:15:2",
            "--backend",
            "compiled",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            "{out}",
        ],
        "sweep",
    ),
}


def _kernel_only(installed: Path, scratch: Path) -> Path:
    """A cache folder holding the installation's precompiled shared code alone: the kernel
    copies and the Rodas4 steps' LU modules (``scalar_lu``), with their machine code."""
    scratch.mkdir(parents=True)
    (scratch / "__pycache__").mkdir()
    for prefix in ("softvalve_kernel_", "softvalve_lu"):
        for f in installed.glob(f"{prefix}*.py"):
            shutil.copy2(f, scratch / f.name)
        for f in (installed / "__pycache__").glob(f"{prefix}*"):
            shutil.copy2(f, scratch / "__pycache__" / f.name)
    for f in installed.glob("precompiled_*"):
        shutil.copy2(f, scratch / f.name)
    return scratch


def _base_installed(base: Path, installed: Path, tmp: Path) -> Path:
    """A cache folder with the base checkout's integrators precompiled: this installation's
    shared code copied in (what has the same text loads), then the base's own precompile."""
    cache = _kernel_only(installed, tmp / "base-installed")
    env = dict(os.environ, SOFTVALVE_CACHE_DIR=str(cache), PYTHONPATH=str(base))
    subprocess.run([sys.executable, "-m", "analog.cli.precompile"], cwd=base, env=env, check=True)
    return cache


def _commit(tree: Path) -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree, capture_output=True, text=True)
    return out.stdout.strip() or "?"


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _one(name: str, installed: Path, tmp: Path, k: int, tree: Path = ROOT) -> dict:
    argv, kind = CASES[name]
    cache = _kernel_only(installed, tmp / f"cache-{k}")
    out = tmp / f"out-{k}"
    env = dict(os.environ, SOFTVALVE_CACHE_DIR=str(cache), PYTHONPATH=str(tree))
    cmd = ANALOG + [
        a.replace("{out}", str(out)).replace("{sequencer_rodas4}", str(tmp / "sequencer.toml")) for a in argv
    ]
    c0, w0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=1800)
    wall, cpu = time.perf_counter() - w0, _children_cpu() - c0
    if proc.returncode != 0:
        raise SystemExit(f"{name}: exit {proc.returncode}: {proc.stderr.strip()[-400:]}")
    if "integrators once per installation" in proc.stderr and "integrate" in _compiled_kernels(cache, installed):
        raise SystemExit(f"{name}: an integrator compiled (run python3 -m analog.cli.precompile first)")
    row = {"wall_s": wall, "cpu_s": cpu}
    if kind == "simulate":
        [run] = json.loads(proc.stdout)["runs"]
        row["compile_s"] = run["stats"]["compile_s"]
        row["kernel_s"] = run["stats"]["kernel_s"]
    shutil.rmtree(cache)
    shutil.rmtree(out, ignore_errors=True)
    return row


def _compiled_kernels(cache: Path, installed: Path) -> str:
    """'integrate' when the run wrote kernel machine code the installation's cache did not have."""
    have = {f.name for f in (installed / "__pycache__").glob("softvalve_kernel_*")}
    new = [f.name for f in (cache / "__pycache__").glob("softvalve_kernel_*") if f.name not in have]
    return "integrate" if new else ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out-json", default=str(HERE / "new_structure.json"))
    ap.add_argument("--out-md", default=str(HERE / "new_structure.md"))
    ap.add_argument("--base", help="another checkout: each case run on it too, in the same rounds")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from analog.backends.compiled.run_cache import cache_dir
    from analog.cli import precompile

    installed = cache_dir()
    if not precompile.is_compiled():
        raise SystemExit(f"no precompiled integrators in {installed}: run python3 -m analog.cli.precompile")
    names = list(CASES)
    trees = {"": (ROOT, installed)}
    rows: dict[str, list[dict]] = {n: [] for n in names}
    load = [os.getloadavg()]
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        if args.base:
            trees["base "] = (Path(args.base).resolve(), _base_installed(Path(args.base).resolve(), installed, tmp))
            rows.update({"base " + n: [] for n in names})
        builtin = (ROOT / "analog" / "scenes" / "builtin" / "sequencer.toml").read_text()
        (tmp / "sequencer.toml").write_text(builtin + '\n[solver.compiled]\nmethod = "rodas4"\n')
        k = 0
        for r in range(args.rounds):
            for name in names[r % len(names) :] + names[: r % len(names)]:
                order = list(trees) if r % 2 == 0 else list(trees)[::-1]  # which tree goes first alternates
                for label in order:
                    tree, cache = trees[label]
                    rows[label + name].append(_one(name, cache, tmp, k, tree))
                    k += 1
                    print(r, label + name, {a: round(b, 2) for a, b in rows[label + name][-1].items()}, flush=True)
    load.append(os.getloadavg())
    med = {n: {m: statistics.median(x[m] for x in rows[n]) for m in rows[n][0]} for n in rows}
    ratio = {  # this / base, the median of the rounds' ratios
        n: {m: statistics.median(a[m] / b[m] for a, b in zip(rows[n], rows["base " + n])) for m in rows[n][0]}
        for n in names
        if args.base
    }
    report = {
        "command": "python3 docs/benchmarks/new_structure.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "nproc": os.cpu_count(),
        "rounds": args.rounds,
        "load_avg": load,
        "median": med,
        "median_ratio_to_base": ratio,
        "runs": rows,
    }
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# A new circuit structure's first compiled run and first sweep, after the precompile",
        "",
        f"- Command: `python3 -m analog.cli.precompile && {report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} rounds, the cases interleaved; "
        f"load average (1/5/15 min) before: {' '.join(f'{x:.2f}' for x in load[0])}, "
        f"after: {' '.join(f'{x:.2f}' for x in load[1])} (a shared machine: the CPU seconds are the steadier)",
        "- Each run: a new process (`python3 -m analog.cli.main ...`) on a cache folder holding the precompiled "
        "integrators and no circuit, so its circuit compiles its field; wall and CPU of the whole process, "
        "and the run's own `compile_s` (numba's compiler lock) from `--json`.",
        "- An auto run compiles the circuit's Jacobian and Rodas4 step only when it reaches a Rodas4 probe "
        "(it then runs again from its start with them; `kernel.AUTO_STANDIN`); a rodas4 run compiles them "
        "first. The rodas4 rows are the whole compile, measured in the same rounds "
        '(`SEQUENCER_RODAS4.toml`: the built-in `sequencer.toml` with `[solver.compiled] method = "rodas4"` '
        "added, since a scene sets its own solver).",
        "",
        "| first run of a new structure | command | whole process, wall s | CPU s | compile_s | kernel_s |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for n in rows:
        m = med[n]
        shown = {"{out}": "DIR", "{sequencer_rodas4}": "SEQUENCER_RODAS4.toml"}
        cmd = "analog " + " ".join(shown.get(a, a) for a in CASES[n.removeprefix("base ")][0])
        extra = f"{m['compile_s']:.2f} | {m['kernel_s']:.3f}" if "compile_s" in m else "- | -"
        lines.append(f"| {n} | `{cmd}` | {m['wall_s']:.2f} | {m['cpu_s']:.2f} | {extra} |")
    if args.base:
        lines += [
            "",
            f"`base`: the checkout `{args.base}` ({_commit(Path(args.base))}; this: {_commit(ROOT)}), its "
            "integrators precompiled into a cache of its own; each case on both in every round, which "
            "goes first alternating. Ratios this / base, medians of the rounds' ratios:",
            "",
            "| case | whole process, wall | compile_s |",
            "|---|---:|---:|",
        ]
        for n in names:
            c = f"{ratio[n]['compile_s']:.2f}" if "compile_s" in ratio[n] else "-"
            lines.append(f"| {n} | {ratio[n]['wall_s']:.2f} | {c} |")
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

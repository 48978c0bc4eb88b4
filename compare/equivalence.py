"""Equivalence suite: every built-in scene and generated random circuits in both back ends.

    python compare/equivalence.py [--random N] [--csv compare/results/equivalence.csv]
                                  [--scenes NAME ...] [--lean-measure REPEATS] [--lean-csv FILE]
    python compare/equivalence.py --scenes --random 0 --csv "" --lean-measure 5   # lean only

Prints one table (metric, ngspice value, scipy value, difference, tolerance, pass) with each
back end's wall time per item, and writes it as CSV. The tolerances and their reasons are in
``analog/studies/equivalence.py``. ``--lean-measure`` adds the lean-vs-everything-on
measurement (median wall time, saved vectors and bytes) for a few scenes.
"""

from __future__ import annotations
from analog.backends.spice.netlist import circuit_netlist

import argparse
import csv
import io
import statistics
import sys
import time
from pathlib import Path

from analog.studies.equivalence import TOLERANCES, compare_random, compare_scene, random_circuit
from analog.scenes.run import run_scene
from analog.scenes.scene import builtin_scene_files, load_scene
from analog.backends.simulate import simulate
from analog.results.files import write_atomic

COLUMNS = [
    "what",
    "pair",
    "metric",
    "a",
    "b",
    "diff",
    "tol_abs",
    "tol_rel",
    "ok",
    "expected",
    "paper_ok_a",
    "paper_ok_b",
    "wall_spice_s",
    "wall_scipy_s",
    "wall_compiled_s",
]
#: every back end runs each item; each pair is compared (scipy, the reference ODE, in both)
PAIRS = (("spice", "scipy"), ("compiled", "scipy"))


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return "" if v is None else str(v)


def equivalence_rows(
    scene_names, n_random: int, n_custom: int = 0, n_physical: int = 0, n_actuator: int = 0
) -> list[dict]:
    """All comparison rows (every pair of ``PAIRS``), each carrying its item's wall times;
    ``n_custom`` more random circuits with a user-defined element (``random_circuit(custom=True)``),
    ``n_physical`` with an element in physical units (``random_circuit(physical=True)``),
    ``n_actuator`` with an actuator of a measured-looking curve (``random_circuit(actuator=True)``;
    its volume trace is compared too)."""
    rows = []
    backends = ("spice", "scipy", "compiled")
    for name in scene_names:
        scene = load_scene(name)
        results = run_scene(scene, backends)
        walls = {f"wall_{b}_s": results[b].wall_s for b in backends}
        for pair in PAIRS:
            for row in compare_scene(scene, results, pair):
                rows.append({**row, **walls})
        print(f"  {name}: " + ", ".join(f"{b} {results[b].wall_s:.2f} s" for b in backends), file=sys.stderr)
    for custom, physical, actuator, count in (
        (False, False, False, n_random),
        (True, False, False, n_custom),
        (False, True, False, n_physical),
        (False, False, True, n_actuator),
    ):
        for seed in range(count):
            with_valve = seed % 2 == 1
            circuit, duration = random_circuit(seed, with_valve, custom, physical, actuator)
            saves = circuit.default_saves() + (["v(c2)"] if actuator else [])
            results = {b: simulate(circuit, duration, b, saves=saves) for b in backends}
            walls = {f"wall_{b}_s": results[b].wall_s for b in backends}
            for pair in PAIRS:
                for row in compare_random(
                    seed, with_valve, results, circuit, duration, pair, custom, physical, actuator
                ):
                    rows.append({**row, **walls})
    return rows


def table(rows: list[dict], columns=COLUMNS) -> str:
    """Aligned text table of the rows."""
    cells = [columns] + [[_cell(r.get(c)) for c in columns] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(columns))]
    return "\n".join("  ".join(row[i].rjust(widths[i]) for i in range(len(columns))) for row in cells)


def to_csv(rows: list[dict], columns=COLUMNS) -> str:
    """The rows as CSV text."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: _cell(r.get(c)) for c in columns})
    return buf.getvalue()


def lean_measure(scene_names, repeats: int) -> list[dict]:
    """Lean vs everything-on, per scene and back end: median wall time of ``repeats`` runs
    (interleaved, so machine noise hits both alike), saved vectors, bytes of saved data. A
    progress bar on stderr (when it is a terminal) counts the runs."""
    from tqdm import tqdm

    out = []
    bar = tqdm(
        total=len(scene_names) * 2 * 2 * repeats,
        desc="lean measure",
        unit="run",
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
        leave=False,
    )
    for name in scene_names:
        scene = load_scene(name)
        for backend in ("spice", "scipy"):
            walls: dict[bool, list[float]] = {True: [], False: []}
            last = {}
            for _ in range(repeats):
                for lean in (True, False):
                    r = simulate(scene.circuit, scene.duration_s, backend, scene.solver, scene.saves, lean=lean)
                    r.raise_for_status()
                    walls[lean].append(r.wall_s)
                    last[lean] = r
                    bar.update()
            row = {
                "scene": name,
                "backend": backend,
                "lean_wall_s": statistics.median(walls[True]),
                "all_wall_s": statistics.median(walls[False]),
            }
            row["ratio_all_over_lean"] = row["all_wall_s"] / row["lean_wall_s"]
            if backend == "spice":
                for lean, key in ((True, "lean"), (False, "all")):
                    text = circuit_netlist(
                        scene.circuit, scene.duration_s, scene.settings_of("spice"), scene.saves, lean=lean
                    )
                    n_vec, n_bytes = _saved_vectors(text)
                    row[f"{key}_vectors"], row[f"{key}_saved_bytes"] = n_vec, n_bytes
                    row[f"{key}_netlist_lines"] = len(text.splitlines())
            out.append(row)
            bar.write(
                f"  lean {name} {backend}: {row['lean_wall_s']:.3f} s vs all {row['all_wall_s']:.3f} s", file=sys.stderr
            )
    bar.close()
    return out


def _saved_vectors(netlist: str) -> tuple[int, int]:
    """(number of vectors ngspice keeps, bytes of their data) for one run of ``netlist``.

    Reaches into the session's shared library (ngSpice_AllVecs): a measurement, not an API."""
    from analog.backends.spice.runner import NgspiceSession

    sess = NgspiceSession.get()
    with sess._lock:
        sess._load(netlist)
        try:
            sess._shared.exec_command("run")
            names = sess._shared._ngspice_shared.ngSpice_AllVecs(sess._shared._ngspice_shared.ngSpice_CurPlot())
            vecs, i = [], 0
            while names[i] != sess._null:
                vecs.append(sess._ffi.string(names[i]).decode())
                i += 1
            cur = sess._ffi.string(sess._shared._ngspice_shared.ngSpice_CurPlot()).decode()
            total = 0
            for v in vecs:
                info = sess._shared._ngspice_shared.ngGet_Vec_Info(f"{cur}.{v}".encode("ascii"))
                total += info.v_length * 8
            return len(vecs), total
        finally:
            sess._clear()


def main(argv=None) -> int:
    """Run the suite; exit 1 if any comparison fails its tolerance."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=6, help="number of random circuits (half with a valve)")
    ap.add_argument(
        "--custom",
        type=int,
        default=0,
        help="number of random circuits with a user-defined element (half with a valve)",
    )
    ap.add_argument(
        "--physical",
        type=int,
        default=0,
        help="number of random circuits with a round tube, round orifice or check valve (half with a valve)",
    )
    ap.add_argument(
        "--actuator",
        type=int,
        default=0,
        help="number of random circuits with an actuator of a measured-looking curve (half with a valve)",
    )
    ap.add_argument("--scenes", nargs="*", default=None, help="built-in scenes (default: all)")
    ap.add_argument(
        "--csv",
        default="runs/equivalence.csv",
        help="table file (default runs/equivalence.csv; the committed one: compare/results/equivalence.csv)",
    )
    ap.add_argument(
        "--lean-measure",
        type=int,
        default=0,
        metavar="REPEATS",
        help="also measure lean vs everything-on (median of REPEATS runs each)",
    )
    ap.add_argument("--lean-scenes", nargs="*", default=["pinch-damping", "sweep-from-oscillation", "sequencer"])
    ap.add_argument(
        "--lean-csv", default="runs/equivalence-lean.csv", help="lean-measure table (default runs/equivalence-lean.csv)"
    )
    args = ap.parse_args(argv)
    names = args.scenes if args.scenes is not None else sorted(builtin_scene_files())
    t0 = time.perf_counter()
    rows = equivalence_rows(names, args.random, args.custom, args.physical, args.actuator)
    print(table(rows))
    print("\ntolerances:")
    for k, t in TOLERANCES.items():
        print(f"  {k}: abs {t.abs:g}, rel {t.rel:g} -- {t.reason}")
    n_bad = sum(1 for r in rows if r["ok"] is False)
    print(f"\n{len(rows)} comparisons, {n_bad} outside tolerance; {time.perf_counter() - t0:.1f} s in all")
    if args.csv:
        path = Path(args.csv)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, to_csv(rows))
        print(f"wrote {path}")
    if args.lean_measure:
        lean_rows = lean_measure(args.lean_scenes, args.lean_measure)
        cols = list(dict.fromkeys(k for r in lean_rows for k in r))
        print(f"\nlean vs everything on (median of {args.lean_measure} runs each):")
        print(table(lean_rows, cols))
        if args.lean_csv:
            write_atomic(Path(args.lean_csv), to_csv(lean_rows, cols))
            print(f"wrote {args.lean_csv}")
    return 1 if n_bad else 0


if __name__ == "__main__":
    sys.exit(main())

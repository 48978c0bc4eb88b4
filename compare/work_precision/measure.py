"""Measuring one configuration: a run through the back end itself, its errors against the
case's reference and the median wall time of repeated runs; and the timings built on it (the
presets, interleaved head-to-head pairs, scaling with simulated time)."""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

from analog.backends.result import Run, failed
from analog.backends import registry
from analog.backends.simulate import run_here
from analog.backends.spice.netlist import valve_measures
from analog.circuit.single_valve import single_valve_circuit
from analog.model.params import ValveSystem

from .. import cases as cs
from ..errors import METRICS, errors, headline
from ..reference import Reference
from .grid import Config
from .table import COLUMNS


#: Timed repeats per point (after one warm-up run); the study asks for at least 5.
REPEATS = 5
#: Once a family's warm-up run exceeds this (s), its tighter tolerances are skipped (each only
#: costs more); the skip is recorded in the CSV as status "skipped".
SLOW_POINT_S = 6.0


def run_once(cfg: Config, case: cs.Case) -> Run:
    """One run of a configuration on a case, through the back end itself (no retry ladder:
    the study measures each setting as it is)."""
    system = case.system
    if cfg.sqrt_eps_kpa is not None:
        system = ValveSystem(system.valve.with_overrides(sqrt_eps_kpa=cfg.sqrt_eps_kpa), system.q_in_slpm, system.c0)
    t0 = time.perf_counter()
    try:
        circuit = single_valve_circuit(system, case.start)
        measures = valve_measures(circuit, case.duration_s) if cfg.backend == "spice" else ()
        if cfg.backend == "spice":  # no retry ladder: the study measures each setting as it is
            from analog.backends.spice.backend import simulate_spice

            assert cfg.spice is not None  # a spice point has its settings
            return simulate_spice(circuit, case.duration_s, cfg.spice, measures=measures)
        record = registry.backend(cfg.backend)
        return run_here(
            circuit, case.duration_s, record, cfg.settings() or record.default_settings(), None, True, measures
        )
    except (ArithmeticError, ValueError, RuntimeError) as exc:  # one bad point must not end the study
        return failed(cfg.backend, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)


def _median(values: list[float]) -> float:
    real = [v for v in values if v is not None and not math.isnan(v)]
    return statistics.median(real) if real else float("nan")


def measure(cfg: Config, case: cs.Case, ref: Reference, repeats: int = REPEATS) -> dict:
    """One CSV row: errors of the warm-up run, median (and min, max) wall time of ``repeats``
    timed runs, and for ngspice the medians of its phases and of its own analysis time."""
    first = run_once(cfg, case)
    errs = errors(first, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    row: dict[str, Any] = {
        "case": case.name,
        "backend": cfg.backend,
        "family": cfg.family,
        "tol": cfg.tol,
        "label": cfg.label(),
        "status": first.status,
        "message": first.message[:200],
        "steps": first.stats.get("steps"),
        "rejected": first.stats.get("rejected"),
        "nfev": first.stats.get("nfev"),
        "settings": repr(cfg.settings()) + (f" sqrt_eps_kpa={cfg.sqrt_eps_kpa:g}" if cfg.sqrt_eps_kpa else ""),
    }
    walls: list[float] = []
    phases: dict[str, list[float]] = {"analysis_s": [], "load_s": [], "run_s": [], "fetch_s": []}
    if first.ok:
        for _ in range(repeats):
            r = run_once(cfg, case)
            walls.append(r.wall_s)
            for k in phases:
                phases[k].append(r.stats.get(k, float("nan")))
    row.update(
        {
            "repeats": len(walls),
            "wall_s": _median(walls),
            "wall_min_s": min(walls) if walls else float("nan"),
            "wall_max_s": max(walls) if walls else float("nan"),
        }
    )
    for k, v in phases.items():
        row[k] = _median(v) if cfg.backend == "spice" else float("nan")
    if cfg.backend == "spice" and first.ok:
        pyspice = row["load_s"] + row["run_s"] + row["fetch_s"]
        row["pyspice_over_analysis"] = pyspice / row["analysis_s"] if row["analysis_s"] > 0 else float("nan")
        row["wall_over_analysis"] = row["wall_s"] / row["analysis_s"] if row["analysis_s"] > 0 else float("nan")
    else:
        row["pyspice_over_analysis"] = row["wall_over_analysis"] = float("nan")
    for k in METRICS:
        row[f"err_{k}"] = errs[k] if first.ok else float("inf")
    row["err_headline"] = headline(errs, ref.features.mode) if first.ok else float("inf")
    return row


def skipped_row(cfg: Config, case: cs.Case) -> dict:
    """A CSV row for a point not run because a looser point of its family was already slow."""
    row: dict[str, Any] = {c: float("nan") for c in COLUMNS}
    row.update(
        {
            "case": case.name,
            "backend": cfg.backend,
            "family": cfg.family,
            "tol": cfg.tol,
            "label": cfg.label(),
            "status": "skipped",
            "repeats": 0,
            "message": f"skipped: a looser point of this family took > {SLOW_POINT_S:g} s",
            "steps": None,
            "rejected": None,
            "nfev": None,
            "settings": "",
        }
    )
    return row


def combine_sweep(rows: list[dict], name: str) -> list[dict]:
    """Rows of the inflow-sweep sub-cases folded into one row per configuration: time is the
    sum of the sub-cases' median times, each error the worst over the sub-cases."""
    by_label: dict[str, list[dict]] = {}
    for r in rows:
        by_label.setdefault(r["label"], []).append(r)
    out = []
    for group in by_label.values():
        row = dict(group[0], case=name)
        row["wall_s"] = sum(g["wall_s"] for g in group)
        row["status"] = "ok" if all(g["status"] == "ok" for g in group) else "failed"
        for k in [*(f"err_{m}" for m in METRICS), "err_headline"]:
            vals = [g[k] for g in group if not math.isnan(g[k])]
            row[k] = max(vals) if vals else float("nan")
        for k in ("analysis_s", "load_s", "run_s", "fetch_s", "steps"):
            vals = [g[k] for g in group if g[k] is not None and not (isinstance(g[k], float) and math.isnan(g[k]))]
            row[k] = sum(vals) if vals else float("nan")
        out.append(row)
    return out


def check_presets(case: cs.Case, ref: Reference, repeats: int) -> list[dict]:
    """Run each preset of ``analog.backends.presets`` on the oscillator case: its measured
    error and median time now, against the error it states."""
    from analog.backends.presets import presets

    out = []
    for name, p in presets().items():
        for backend, settings in p.settings.items():
            cfg = Config(backend, f"preset {name} {backend}", 0.0, **{backend: settings})
            row = measure(cfg, case, ref, repeats)
            row["preset"], row["stated_error"] = name, p.stated_error
            row["meets"] = row["err_headline"] <= p.stated_error
            out.append(row)
    return out


def scaling(durations: tuple[float, ...], repeats: int) -> list[dict]:
    """Median time of the balanced presets on the oscillator for each simulated duration, and
    time per simulated second (flat when cost grows linearly). The two back ends alternate run
    by run, so that a change of the machine's load hits both alike."""
    from analog.backends.presets import solver_preset

    p = solver_preset("balanced")
    cfgs = [
        Config("spice", "balanced spice", 0.0, spice=p.settings["spice"]),
        Config("scipy", "balanced scipy", 0.0, scipy=p.settings["scipy"]),
    ]
    out = []
    for d in durations:
        case = cs.oscillator(d)
        walls: dict[str, list[float]] = {c.backend: [] for c in cfgs}
        for c in cfgs:
            run_once(c, case)
        for _ in range(repeats):
            for c in cfgs:
                walls[c.backend].append(run_once(c, case).wall_s)
        for backend, w in walls.items():
            med = statistics.median(w)
            out.append({"backend": backend, "duration_s": d, "wall_s": med, "wall_per_sim_s": med / d})
    return out


def head_to_head(a: Config, b: Config, case: cs.Case, pairs: int = 9) -> dict:
    """Time ratio b / a measured in interleaved pairs (a, b, a, b, ...) after one warm-up of each,
    so that a change of the shared machine's load hits both alike: median of the per-pair ratios,
    and the medians of each side."""
    run_once(a, case)
    run_once(b, case)
    ta, tb = [], []
    for _ in range(pairs):
        ta.append(run_once(a, case).wall_s)
        tb.append(run_once(b, case).wall_s)
    return {
        "a": a.label(),
        "b": b.label(),
        "pairs": pairs,
        "a_wall_s": statistics.median(ta),
        "b_wall_s": statistics.median(tb),
        "ratio_b_over_a": statistics.median(y / x for x, y in zip(ta, tb)),
    }

"""How much each compressible effect changes one circuit: the scene run with its [gas] table
set to each effect alone and to all of them together (``analog gas-effects``).

The effects (``model/compressible``, docs/model.md "Compressibility"): the orifices' density at
the mean pressure, choked flow (ISO 6358, which holds the density at the upstream pressure too)
and adiabatic filling of the chambers given by their volume. The scene's own [gas] table, if
any, is replaced by each variant's. Each row reports the valve's metrics over the scene's first
check window (mode, period, peak and trough pressure) and the mean flow of each orifice there,
with the change against the variant without any effect.
"""

from __future__ import annotations

import math

import numpy as np

from analog.model.params import ParameterError
from analog.scenes.run import check_rows, run_scene
from analog.scenes.scene import GAS_KEYS, gas_targets, load_scene_data, parse_scene
from analog.studies.gas_defaults import DEFAULT_SCENE

#: (name, [gas] table) of each variant; the first is the analogue's laws, the reference
VARIANTS: tuple[tuple[str, dict[str, str]], ...] = (
    ("none (the analogue)", {}),
    ("orifice density at the mean pressure", {"orifice_law": "mean_density"}),
    ("choked orifice flow (ISO 6358)", {"orifice_law": "choked"}),
    ("adiabatic chamber filling", {"chamber_process": "adiabatic"}),
    ("all: choked flow + adiabatic chamber", {"orifice_law": "choked", "chamber_process": "adiabatic"}),
)


def mean_flow_slpm(result, trace: str, t_from_s: float, t_to_s: float) -> float:
    """Time-averaged flow of ``trace`` (SLPM) over [t_from_s, t_to_s] on the run's own points."""
    t, q = result.t_s, result.traces[trace]
    keep = (t >= t_from_s) & (t <= t_to_s)
    return float(np.trapezoid(q[keep], t[keep]) / (t[keep][-1] - t[keep][0]))


def gas_variant_scene(scene_name: str, table: dict):
    """The scene ``scene_name`` (built-in or .toml) with its [gas] table replaced by ``table``
    (an empty table: none, the analogue's laws)."""
    data, source, folder = load_scene_data(scene_name)
    data = {k: v for k, v in data.items() if k != "gas"}
    return parse_scene({**data, "gas": table} if table else data, source, folder)


def scene_variants(scene_name: str) -> tuple:
    """The VARIANTS whose [gas] keys reach an element of the scene (orifices for the orifice
    laws, chambers given by volume_ml for the process), the analogue first. ParameterError when
    none does, or when an element sets its own gas law or process (the study varies the scene's
    [gas] table; an element's own setting would hold in every row)."""
    data, source, _ = load_scene_data(scene_name)
    specs = [e for e in data.get("elements", []) if isinstance(e, dict)]
    for e in specs:  # the fields [gas] sets as defaults, on the kinds it sets them
        own = [field for kinds, field, _ in GAS_KEYS.values() if e.get("kind") in kinds and field in e]
        if own:
            raise ParameterError(
                f"gas-effects: element {e.get('name', '?')} of scene {source} sets its own "
                f"{' and '.join(own)}; the study varies the scene's [gas] table, so leave it there"
            )
    reach = {key: bool(gas_targets(key, specs)) for key in ("orifice_law", "chamber_process")}
    kept = tuple(v for v in VARIANTS if all(reach[k] for k in v[1]))
    if len(kept) == 1:
        raise ParameterError(
            f"gas-effects: scene {source} has no orifice and no chamber given by volume_ml: "
            "no effect of [gas] reaches it"
        )
    return kept


def gas_effect_rows(scene_name: str = DEFAULT_SCENE, backend: str = "scipy") -> list[dict]:
    """One row per variant that reaches the scene (``scene_variants``): the valve's metrics over
    the first check window and each orifice's mean flow, in back end ``backend``."""
    rows = []
    for label, table in scene_variants(scene_name):
        scene = gas_variant_scene(scene_name, table)
        if not scene.checks:
            raise ParameterError(f"gas-effects: scene {scene.name} has no check window to measure")
        check = scene.checks[0]
        result = run_scene(scene, (backend,))[backend]
        (metrics,) = [
            r
            for r in check_rows(scene, {backend: result})
            if r["t_from_s"] == check.t_from_s and r["valve"] == check.valve
        ]
        row = {
            "variant": label,
            "gas": table,
            "mode": metrics["mode"],
            **{k: metrics.get(k, math.nan) for k in ("period_s", "dp_max_kpa", "dp_min_kpa")},
        }
        for e in scene.circuit.elements:
            if getattr(e, "KIND", "") in ("orifice", "round_orifice") and f"q({e.name})" in result.traces:
                row[f"q({e.name})"] = mean_flow_slpm(result, f"q({e.name})", check.t_from_s, check.t_to_s)
        rows.append(row)
    return rows


def _change(value: float, reference: float) -> str:
    if math.isnan(value) or math.isnan(reference) or reference == 0:
        return ""
    return f" ({100.0 * (value - reference) / abs(reference):+.1f} %)"


def gas_effects_markdown(rows: list[dict], scene_name: str, backend: str, command: str) -> str:
    """The rows as a markdown table, each value with its change against the first row."""
    flows = [k for k in rows[0] if k.startswith("q(")]
    head = ["effect", "[gas]", "mode", "period s", "p max kPa", "p min kPa"] + [f"mean {q} SLPM" for q in flows]
    lines = [
        f"Scene `{scene_name}`, back end {backend}; `{command}`",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    ref = rows[0]
    for r in rows:
        gas = ", ".join(f'{k} = "{v}"' for k, v in r["gas"].items()) or "(none)"
        cells = [r["variant"], gas, r["mode"]]
        for key, digits in (("period_s", 4), ("dp_max_kpa", 2), ("dp_min_kpa", 2), *((q, 2) for q in flows)):
            v = r.get(key, math.nan)
            cells.append("-" if math.isnan(v) else f"{v:.{digits}f}{_change(v, ref.get(key, math.nan))}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"

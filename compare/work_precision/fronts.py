"""Pareto fronts of cost (median wall time, s) against error, and the cheapest point of a back
end under an error bound."""

from __future__ import annotations

import math

from analog.backends.registry import BUILTIN_NAMES

from ..errors import METRICS


def pareto_front(points: list[tuple[float, float, str]]) -> list[tuple[float, float, str]]:
    """The non-dominated (time, error, label) points, by increasing time: each buys a strictly
    smaller error than every cheaper point. Non-finite points are left out."""
    finite = sorted((p for p in points if math.isfinite(p[0]) and math.isfinite(p[1])), key=lambda p: (p[0], p[1]))
    front, best = [], math.inf
    for p in finite:
        if p[1] < best:
            front.append(p)
            best = p[1]
    return front


def front_is_monotone(front: list[tuple[float, float, str]]) -> bool:
    """True when along the front more time never buys a worse (or equal) error."""
    return all(b[0] >= a[0] and b[1] < a[1] for a, b in zip(front, front[1:]))


def fronts(rows: list[dict], metrics: tuple[str, ...] = ("headline", *METRICS)) -> dict:
    """{case: {metric: {"all": front over every back end, "spice": ..., "scipy": ..., "compiled": ...}}}."""
    out: dict = {}
    for case in sorted({r["case"] for r in rows}):
        out[case] = {}
        for m in metrics:
            key = f"err_{m}"
            sel = [r for r in rows if r["case"] == case and not math.isnan(r[key])]
            if not sel:
                continue
            out[case][m] = {
                b: pareto_front([(r["wall_s"], r[key], r["label"]) for r in sel if b == "all" or r["backend"] == b])
                for b in ("all", *BUILTIN_NAMES)
                if b == "all" or any(r["backend"] == b for r in sel)
            }
    return out


def cheapest(rows: list[dict], case: str, backend: str, max_error: float, metric: str = "headline") -> dict | None:
    """The cheapest row of a back end on a case whose error is at most ``max_error``."""
    ok = [r for r in rows if r["case"] == case and r["backend"] == backend and r[f"err_{metric}"] <= max_error]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None

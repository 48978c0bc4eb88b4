"""A valve's mode bounds (``model.modes.mode_bounds``: where Eq. 19's folds and the open curve's
pressure minimum lie) kept on disk beside the compiled code, so that a compiled map in a new
process names its steady rows without sympy or scipy: the search lambdifies the valve's laws
(sympy) and locates the folds with brentq (scipy), about 0.8 s of imports that a map whose
valve was seen before would otherwise pay in every process.

An entry is keyed by the valve's fields except the damping (Eq. 19 has no damping: a map over
b and Q_in has one valve here), by ``run_cache.code_digest`` (the model's code among it) and
by this module's code and scipy's version; it holds the four positions and the flag of
``ModeBounds`` as JSON (floats written exactly). An entry that cannot be read is searched again
and written anew. Entries live in the cache folder's ``bounds`` folder
(``backends/compiled/folder.py``), bounded as the run entries are.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from functools import lru_cache
from pathlib import Path

from analog.backends.atomic import write_atomic
from analog.backends.compiled.folder import cache_dir
from analog.backends.compiled.run_cache import bound_entries, canonical, code_digest
from analog.model.memo import memo
from analog.model.mode_names import ModeBounds, bounds_fields
from analog.model.params import ValveParams

#: (cache folder, key text) -> the bounds read or found in this process (``model.memo``'s bound)
_FOUND: dict[tuple[str, str], ModeBounds] = {}


def kept_mode_bounds(valve: ValveParams) -> ModeBounds:
    """``model.modes.mode_bounds(valve)`` (mm), from this machine's cache when a valve with the
    same fields but the damping was searched before, else searched and kept."""
    folder = cache_dir()
    text = _key_text(valve)
    return memo(_FOUND, (str(folder), text), lambda: _kept(folder, text, valve))


def _kept(folder, text: str, valve: ValveParams) -> ModeBounds:
    path = folder / "bounds" / (hashlib.sha256((_digest() + "\n" + text).encode()).hexdigest()[:32] + ".json")
    bounds = _read(path)
    if bounds is None:
        from analog.model.modes import mode_bounds

        bounds = mode_bounds(valve)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, json.dumps(_as_json(bounds)))
            bound_entries(path.parent)
        except OSError:  # a cache it cannot write: the next process searches again
            pass
    return bounds


def _key_text(valve: ValveParams) -> str:
    return "ValveParams(" + ",".join(f"{name}={canonical(value)}" for name, value in bounds_fields(valve)) + ")"


@lru_cache(maxsize=1)
def _digest() -> str:
    """The code that finds the bounds (the model's, in ``code_digest``), this module's (the key
    and the entry's form) and scipy's version (its root finder)."""
    from importlib.metadata import version

    own = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()
    return f"{code_digest()} {own} scipy {version('scipy')}"


def _as_json(bounds: ModeBounds) -> dict:
    kinds = {f.name: bool if f.name == "by_folds" else float for f in dataclasses.fields(bounds)}
    return {name: kind(getattr(bounds, name)) for name, kind in kinds.items()}


def _read(path) -> ModeBounds | None:
    """The bounds of an entry; None when there is none or it cannot be read as one."""
    try:
        data = json.loads(path.read_text())
        names = [f.name for f in dataclasses.fields(ModeBounds)]
        if not isinstance(data, dict) or sorted(data) != sorted(names):
            return None
        floats = [data[n] for n in names if n != "by_folds"]
        if not all(isinstance(v, float) for v in floats) or not isinstance(data["by_folds"], bool):
            return None
        return ModeBounds(**data)
    except (OSError, ValueError):
        return None

"""A bounded memo for the model's searches (folds, spring extrema) and the compiled laws of the
ODE back end: found once per key, the store emptied when it reaches a bound, so that a long
sweep over many valves or structures stays small."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import TypeVar

T = TypeVar("T")

#: entries a store holds before it is emptied
LIMIT = 1024


def memo(store: dict, key: Hashable, compute: Callable[[], T], limit: int = LIMIT) -> T:
    """``store[key]``, computed by ``compute()`` the first time the key is asked for (the store
    emptied first when it already holds ``limit`` entries)."""
    if key not in store:
        if len(store) >= limit:
            store.clear()
        store[key] = compute()
    return store[key]

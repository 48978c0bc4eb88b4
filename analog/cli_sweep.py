"""``analog sweep``: parameter sweeps on any concurrent.futures executor."""

from __future__ import annotations


def register(sub) -> None:
    """Add the sweep subcommand to the ``analog`` parser (none yet)."""

"""``analog scenes``: the built-in scenes, listed and run from the command line."""

from __future__ import annotations


def register(sub) -> None:
    """Add the scene subcommands to the ``analog`` parser (none yet)."""

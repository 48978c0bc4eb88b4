"""``analog analyze`` and ``analog figures``: phase-plane analysis from the command line."""

from __future__ import annotations


def register(sub) -> None:
    """Add the analysis subcommands to the ``analog`` parser (none yet)."""

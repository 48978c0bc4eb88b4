"""``analog bench``: the accuracy-versus-time study from the command line."""

from __future__ import annotations


def register(sub) -> None:
    """Add the study subcommands to the ``analog`` parser (none yet)."""

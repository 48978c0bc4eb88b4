"""The built-in scenes as files and one-line summaries, without loading them.

A module of its own with no analog imports, so ``analog scenes`` lists the built-in scenes
without building their circuits (sympy, numpy): each line is the scene's ``name`` and ``title``
as its TOML file gives them, in the form ``Scene.summary`` prints (``summary_line``). Loading a
scene (``scene.load_scene``) checks everything else; a test keeps this list equal to the
summaries of the loaded scenes.
"""

from __future__ import annotations

import tomllib
from importlib import resources


def builtin_scene_files() -> dict:
    """Built-in scene name -> its TOML file (package data in analog/scenes/builtin)."""
    folder = resources.files("analog.scenes") / "builtin"
    return {p.name[:-5]: p for p in sorted(folder.iterdir(), key=lambda p: p.name) if p.name.endswith(".toml")}


def summary_line(name: str, title: str) -> str:
    """One line for ``analog scenes``: ``name: title``."""
    return f"{name}: {title}"


def builtin_summaries() -> list[str]:
    """The summary line of every built-in scene, from its TOML file's ``name`` and ``title``
    (the title defaults to the name, as ``parse_scene`` has it)."""
    lines = []
    for path in builtin_scene_files().values():
        data = tomllib.loads(path.read_text())
        lines.append(summary_line(data["name"], data.get("title", data["name"])))
    return lines

"""Code a reader can hold: no function over 120 lines, and a module over 600 lines says why in
its docstring (a paragraph starting ``Its length:``)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_FUNCTION_LINES = 120
MAX_MODULE_LINES = 600


def _sources():
    for folder in ("analog", "compare"):
        yield from sorted((ROOT / folder).rglob("*.py"))


def test_no_function_over_120_lines():
    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {n} lines")
    assert not long, "\n".join(long)


def test_a_long_module_says_why():
    silent = []
    for path in _sources():
        text = path.read_text()
        n = len(text.splitlines())
        if n > MAX_MODULE_LINES and "Its length:" not in (ast.get_docstring(ast.parse(text)) or ""):
            silent.append(f"{path.relative_to(ROOT)}: {n} lines")
    assert not silent, "\n".join(silent)

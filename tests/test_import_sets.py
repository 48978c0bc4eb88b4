"""The command line starts fast: building the parser, every ``--help`` and the listing commands
(``params``, ``elements``, ``scenes``) load none of the heavy libraries; each sub-command imports
what it runs inside its own function (measured in docs/benchmarks/startup.md)."""

import argparse
import json
import subprocess
import sys

import pytest

#: what a listing or a help page must not load (seconds of imports on a busy machine; numpy
#: alone is 0.1-0.2 s, half of such a command's whole process)
HEAVY = ("numpy", "scipy", "sympy", "numba", "matplotlib", "PySpice")


def _loaded_after(argv: list[str]) -> tuple[list[str], int, str]:
    """The HEAVY top-level packages in ``sys.modules`` after ``analog.cli.main.main(argv)`` in
    a fresh interpreter, its exit status and its stdout."""
    code = (
        "import io, contextlib, json, sys\n"
        "import analog.cli.main as m\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out):\n"
        "    try:\n"
        f"        status = m.main({argv!r})\n"
        "    except SystemExit as exc:\n"
        "        status = exc.code\n"
        f"heavy = sorted({{k.split('.')[0] for k in sys.modules}} & set({HEAVY!r}))\n"
        "print(json.dumps({'heavy': heavy, 'status': status, 'out': out.getvalue()}))\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    got = json.loads(run.stdout.splitlines()[-1])
    return got["heavy"], got["status"], got["out"]


def _command_paths() -> list[list[str]]:
    """Every (sub-)command of the parser as its argv prefix: ``[simulate]``, ``[analyze, cycles]``, ..."""
    from analog.cli.main import build_parser

    def walk(parser, prefix):
        sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        if sub is None:
            return [prefix]
        paths = [prefix] if prefix else []
        for name, child in sub.choices.items():
            paths += walk(child, prefix + [name])
        return paths

    return walk(build_parser(), [])


HELP_COMMANDS = [["--help"]] + [path + ["--help"] for path in _command_paths()]
LISTINGS = [["params"], ["elements"], ["elements", "valve"], ["elements", "--json"], ["scenes"]]


@pytest.mark.parametrize("argv", HELP_COMMANDS + LISTINGS, ids=" ".join)
def test_help_and_listings_load_no_heavy_library(argv):
    heavy, status, out = _loaded_after(argv)
    assert status in (0, None), out
    assert out.strip(), "the command printed nothing"
    assert heavy == [], f"analog {' '.join(argv)} loaded {heavy}"


def _help_of(parser: argparse.ArgumentParser, path: list[str]) -> str:
    """The help page of the (sub-)command ``path`` of ``parser``."""
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return parser.format_help()


@pytest.mark.parametrize("path", [[]] + _command_paths(), ids=lambda p: " ".join(p) or "analog")
def test_the_parser_of_one_command_helps_as_the_whole_parser(path):
    # main builds only the sub-command its argv names (the others are a name and a help line):
    # that command's page, and the top level's list of commands, are those of the whole parser
    from analog.cli.main import build_parser

    whole = build_parser()
    for argv in (path + ["--help"], path + ["--json"]):
        assert _help_of(build_parser(argv), path) == _help_of(whole, path)
    if path:  # the others are left unbuilt: what makes the listings start fast
        sub = next(a for a in build_parser(path)._actions if isinstance(a, argparse._SubParsersAction))
        others = [p for name, p in sub.choices.items() if name != path[0]]
        assert others and all(len(p._actions) == 1 for p in others)  # --help alone


def _analog_modules_after(argv: list[str]) -> list[str]:
    """The modules of the package in ``sys.modules`` after ``main(argv)`` in a fresh interpreter."""
    code = (
        "import io, contextlib, sys\n"
        "import analog.cli.main as m\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        m.main({argv!r})\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print(' '.join(sorted(k for k in sys.modules if k.split('.')[0] == 'analog')))\n"
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()


def test_the_command_list_imports_no_command_module():
    # ``analog --help`` reads the names and help lines from analog.cli.commands alone
    assert _analog_modules_after(["--help"]) == [
        "analog",
        "analog.cli",
        "analog.cli.commands",
        "analog.cli.main",
        "analog.model",
        "analog.model.params",  # ParameterError, which main catches
    ]


@pytest.mark.parametrize("command", ["elements", "params", "scenes"])
def test_a_listing_imports_its_own_command_module_alone(command):
    from analog.cli.commands import COMMANDS

    loaded = _analog_modules_after([command])
    assert COMMANDS[command][0] in loaded
    others = [module for name, (module, _) in COMMANDS.items() if name != command]
    assert [m for m in loaded if m in others or m.startswith("analog.cli.analyze")] == []


def test_help_lists_every_command():
    # the walk above sees the sub-commands (a parser built without them would pass trivially)
    names = {path[0] for path in _command_paths()}
    assert {"simulate", "scenes", "elements", "params", "analyze", "sweep"} <= names
    assert ["analyze", "sensitivity"] in _command_paths()


def test_a_command_that_runs_still_loads_what_it_runs():
    # the guard above is not vacuous: a real run of the scipy back end loads scipy
    heavy, status, _ = _loaded_after(["simulate", "--backend", "scipy", "--duration", "0.05", "--json"])
    assert status == 0
    assert "scipy" in heavy and "numpy" in heavy


def test_a_run_whose_stderr_is_no_terminal_loads_no_progress_bar():
    # the bar is drawn on a terminal only; tqdm (and the importlib.metadata it imports) is not
    # loaded for a piped run
    code = (
        "import io, contextlib, sys\n"
        "import analog.cli.main as m\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    status = m.main(['simulate', '--backend', 'scipy', '--duration', '0.05', '--json'])\n"
        "print(status, 'tqdm' in sys.modules, 'scipy' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.split() == ["0", "False", "True"]


def test_the_scene_listing_is_the_loaded_scenes_summaries():
    # ``analog scenes`` lists from the TOML files without loading them: the same lines
    from analog.scenes.catalogue import builtin_summaries
    from analog.scenes.scene import builtin_scenes

    assert builtin_summaries() == [s.summary for s in builtin_scenes()]


def test_the_parser_offers_exactly_the_sensitivity_outputs():
    # the parser's --output choices come from the light module; the analysis defines one output each
    from analog.analysis.sensitivity_outputs import OUTPUTS
    from analog.analysis.sensitivity_points import OUTPUT_POINTS

    assert list(OUTPUTS) == list(OUTPUT_POINTS)
    assert all(OUTPUTS[k].point == OUTPUT_POINTS[k] for k in OUTPUTS)


@pytest.mark.compiled
def test_a_compiled_run_of_a_kept_circuit_loads_no_sympy_and_none_of_scipys_numerics():
    # the first run may compile (or find the structure's code) and keeps the circuit's layout;
    # the second builds no expression. numba itself imports scipy's package and its linalg
    # (its version and BLAS checks when it loads machine code): those are numba's, not ours
    argv = ["simulate", "--backend", "compiled", "--duration", "1", "--json"]
    _loaded_after(argv)
    heavy, status, out = _loaded_after(argv)
    assert status == 0 and json.loads(out)["runs"][0]["status"] == "ok"
    assert "sympy" not in heavy and "numba" in heavy
    code = (
        "import io, contextlib, sys\n"
        "import analog.cli.main as m\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    m.main({argv!r})\n"
        "print(' '.join(sorted(k for k in sys.modules if k.startswith('scipy.'))))\n"
    )
    scipy_modules = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    heavy_parts = ("optimize", "integrate", "interpolate", "special", "sparse")
    ours = [m for m in scipy_modules if m.split(".")[1] in heavy_parts]
    assert ours == [], ours


@pytest.mark.compiled
def test_a_compiled_map_of_a_kept_case_loads_no_sympy_and_none_of_scipys_numerics(tmp_path):
    # the first map keeps its case's layout and its valve's mode bounds; a second map of the
    # same case, over other points, builds no expression and searches no fold
    def modules_after(out, grid):
        argv = ["sweep", "--model", "modified", "--start", "closed", "--duration", "3", "--backend", "compiled"]
        argv += ["--grid", grid, "--grid", "qin=5:15:2", "--out", str(out)]
        code = (
            "import io, contextlib, sys\n"
            "import analog.cli.main as m\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    status = m.main({argv!r})\n"
            "print(status, ' '.join(sorted(k for k in sys.modules if k.split('.')[0] in ('sympy', 'scipy'))))\n"
        )
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        status, *names = run.stdout.split()
        assert status == "0" and (out / "points.csv").read_text().count("\n") == 5, run.stderr
        return names

    modules_after(tmp_path / "first", "damping=10:20:2")
    names = modules_after(tmp_path / "second", "damping=30:40:2")
    assert not [m for m in names if m.split(".")[0] == "sympy"]
    heavy_parts = ("optimize", "integrate", "interpolate", "special", "sparse")
    assert not [m for m in names if "." in m and m.split(".")[1] in heavy_parts]


def test_the_console_script_imports_nothing_before_main_guards_ctrl_c():
    """The console script imports ``analog.cli.main`` before it calls ``main``, whose first
    ``try`` turns a Ctrl-C into one line: so that import loads no other module of the package
    (nor numpy), and an interrupt while the sub-commands load lands inside that ``try``."""
    code = (
        "import sys\n"
        "import analog.cli.main\n"
        "print(sorted(k for k in sys.modules if k.split('.')[0] in ('analog', 'numpy')))\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "['analog', 'analog.cli', 'analog.cli.main']"

"""The generated files of ``netlists/`` (a test checks that they are current): the libraries
``valve.lib`` and ``elements.lib``, the single-valve examples, and the built-in scenes as plain
netlists in ``netlists/scenes/``. Each example ``.include``s the libraries and carries ``.meas``
lines (for a scene, per check window), so ``ngspice -b netlists/scenes/<name>.cir`` prints
Delta p max/min per window and the dome position at each window's end."""

from __future__ import annotations

from pathlib import Path

from analog.backends.settings import SpiceSettings
from analog.backends.spice.library import (
    GENERATED_HEADER,
    HEADER,
    LIBRARY_FILE,
    NETLIST_DIR,
    element_library,
    valve_library,
)
from analog.backends.spice.netlist import circuit_netlist, system_netlist
from analog.model.params import ValveSystem, preset
from analog.results.files import write_atomic
from analog.scenes.measures import measure_lines
from analog.scenes.scene import Scene, builtin_scenes
from analog.scenes.single_valve import start_state

SCENE_DIR = NETLIST_DIR / "scenes"
INCLUDES = ["../valve.lib", "../elements.lib"]


def scene_netlist(scene: Scene) -> str:
    """Text of ``netlists/scenes/<name>.cir``."""
    body = circuit_netlist(scene.circuit, scene.duration_s, scene.settings_of("spice"), scene.saves, include=INCLUDES)
    head, end = body.rsplit(".end", 1)
    return "\n".join(
        [
            HEADER,
            f"* run with: ngspice -b netlists/scenes/{scene.name}.cir",
            f"* {scene.paper}: {scene.name} (see `analog scenes {scene.name}`)",
            head.rstrip("\n"),
            *measure_lines(scene),
            ".end" + end,
        ]
    )


def scene_netlists() -> dict[str, str]:
    """File name -> text for every built-in scene."""
    return {f"{s.name}.cir": scene_netlist(s) for s in builtin_scenes()}


def write_scene_netlists(folder: Path = SCENE_DIR) -> list[Path]:
    """Regenerate ``netlists/scenes/*.cir``."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in scene_netlists().items():
        write_atomic(folder / name, text)
        paths.append(folder / name)
    return paths


def write_library(folder: Path = NETLIST_DIR) -> Path:
    """Regenerate ``netlists/elements.lib``; returns its path."""
    path = folder / LIBRARY_FILE
    write_atomic(path, element_library())
    return path


def example_netlists() -> dict[str, str]:
    """File name -> text of the single-valve example netlists in ``netlists/`` (all
    ``.include valve.lib``).

    oscillator.cir: initial model, Q_in = 4 SLPM, b = 20, from the closed start (oscillates).
    coexistence-closed.cir / coexistence-equilibrium.cir: modified model, Q_in = 15, b = 20,
    from the closed start (oscillates) and beside the regulation equilibrium (regulates).
    """
    settings = SpiceSettings()
    cases = {
        "oscillator.cir": (ValveSystem(preset("initial", damping=20.0), 4.0), "closed"),
        "coexistence-closed.cir": (ValveSystem(preset("modified", damping=20.0), 15.0), "closed"),
        "coexistence-equilibrium.cir": (ValveSystem(preset("modified", damping=20.0), 15.0), "equilibrium"),
    }
    out = {}
    for name, (system, start) in cases.items():
        text = system_netlist(system, start_state(system, start), 30.0, settings, include="valve.lib", measures=True)
        out[name] = f"{GENERATED_HEADER}\n* run with: ngspice -b netlists/{name}\n{text}"
    return out


def write_examples(folder: Path = NETLIST_DIR) -> list[Path]:
    """Regenerate ``valve.lib`` and the single-valve example netlists in ``folder``."""
    files = {"valve.lib": valve_library(), **example_netlists()}
    paths = []
    for name, text in files.items():
        write_atomic(folder / name, text)
        paths.append(folder / name)
    return paths

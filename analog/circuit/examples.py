"""The built-in scenes as plain netlists in ``netlists/scenes/`` (generated; a test checks that
they are current): each ``.include``s the libraries and carries ``.meas`` lines for its check
windows, so ``ngspice -b netlists/scenes/<name>.cir`` prints Delta p max/min per window and the
dome position at each window's end."""

from __future__ import annotations

from pathlib import Path

from ..netlist import NETLIST_DIR, fmt
from .library import HEADER
from .names import ATMOSPHERE
from .scene import Scene, builtin_scenes

SCENE_DIR = NETLIST_DIR / "scenes"
INCLUDES = ["../valve.lib", "../elements.lib"]


def measure_lines(scene: Scene) -> list[str]:
    """``.meas`` lines of the scene's check windows (names: <valve>_w<i>_dp_max/_dp_min/_x_end)."""
    lines = []
    for i, check in enumerate(scene.checks, start=1):
        v = scene.circuit.element(check.valve)
        probe = f"v({v.inlet})" if v.outlet == ATMOSPHERE else f"v({v.inlet},{v.outlet})"
        span = f"from={fmt(check.t_from_s)} to={fmt(check.t_to_s)}"
        tag = f"{v.name}_w{i}"
        lines += [f"* window {i}: {fmt(check.t_from_s)}-{fmt(check.t_to_s)} s, the paper reports {check.mode}",
                  f".meas tran {tag}_dp_max MAX {probe} {span}",
                  f".meas tran {tag}_dp_min MIN {probe} {span}",
                  f".meas tran {tag}_x_end FIND v(x{v.name}.dome) AT={fmt(check.t_to_s)}"]
    return lines


def scene_netlist(scene: Scene) -> str:
    """Text of ``netlists/scenes/<name>.cir``."""
    body = scene.circuit.netlist(scene.duration_s, scene.spice, scene.saves, include=INCLUDES)
    head, end = body.rsplit(".end", 1)
    return "\n".join([HEADER, f"* run with: ngspice -b netlists/scenes/{scene.name}.cir",
                      f"* {scene.paper}: {scene.name} (see `analog scenes {scene.name}`)",
                      head.rstrip("\n"), *measure_lines(scene), ".end" + end])


def scene_netlists() -> dict[str, str]:
    """File name -> text for every built-in scene."""
    return {f"{s.name}.cir": scene_netlist(s) for s in builtin_scenes()}


def write_scene_netlists(folder: Path = SCENE_DIR) -> list[Path]:
    """Regenerate ``netlists/scenes/*.cir``."""
    from ..output import write_atomic
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in scene_netlists().items():
        write_atomic(folder / name, text)
        paths.append(folder / name)
    return paths

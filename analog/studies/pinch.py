"""Does the physical pinch of Fig. 1 leave the valve regulating? A grid over pinch depth,
length, release and phase on the circuit of the ``pinch-tube`` scene (scipy back end).

    python -m analog.studies.pinch [--quick]

For each pinch r (kPa/SLPM, the open tube is 0.3) and hold time, the pinch starts at three
phases of the oscillation (t = 10, 10.6, 11.2 s) and the mode over t = 27-35 s is counted.
Two releases: abrupt (1 ms edges) and gradual (pressed in 0.2 s, released over 2 s with r
falling geometrically, as a squeezed gap reopens).
"""

from __future__ import annotations

import argparse
import sys
from typing import cast

from analog.results.metrics import compute_metrics
from analog.circuit.profiles import Profile
from analog.scenes.scene import load_scene
from analog.circuit.circuit import Circuit
from analog.circuit.elements import Pinch, Valve
from analog.backends.simulate import simulate

PHASES_S = (10.0, 10.6, 11.2)
OPEN_R = 0.3


def pinch_schedule(depth: float, hold_s: float, t_on_s: float, gradual: bool) -> Profile:
    """r(t) of one pinch: abrupt (1 ms edges) or pressed in 0.2 s and released geometrically
    over 2 s in 6 steps."""
    if not gradual:
        return Profile.pulse(OPEN_R, depth, t_on_s, t_on_s + hold_s, 1e-3)
    t_rel = t_on_s + 0.2 + hold_s
    release = tuple((t_rel + 2.0 * k / 6, depth * (OPEN_R / depth) ** (k / 6)) for k in range(1, 7))
    return Profile(((0.0, OPEN_R), (t_on_s, OPEN_R), (t_on_s + 0.2, depth), (t_rel, depth)) + release)


def regulating_count(depth: float, hold_s: float, gradual: bool) -> int:
    """Of the three pinch phases, how many leave the valve regulating over t = 27-35 s."""
    scene = load_scene("pinch-tube")
    # the scene's elements of those names are a valve and a pinch
    valve = cast(Valve, scene.circuit.element("valve"))
    n = 0
    for t_on in PHASES_S:
        pinch = cast(Pinch, scene.circuit.element("pinch"))
        new = Pinch(pinch.name, pinch.a, pinch.b, pinch_schedule(depth, hold_s, t_on, gradual), pinch.law)
        circuit = Circuit(
            tuple(new if e.name == pinch.name else e for e in scene.circuit.elements),
            scene.circuit.initial_kpa,
            scene.circuit.title,
        )
        r = simulate(circuit, 35.0, "scipy", scene.solver, saves=scene.saves).raise_for_status()
        n += compute_metrics(r.valve(valve.name), valve.valve, 27.0, 35.0).mode == "regulation"
    return n


def main(argv=None) -> int:
    """Print the grid: regulating phases out of 3 per depth and hold time."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 2 x 2 corner of the grid")
    args = ap.parse_args(argv)
    depths = (3.0, 30.0) if args.quick else (1.0, 3.0, 5.0, 10.0, 30.0, 100.0)
    holds = (0.5, 3.0) if args.quick else (0.5, 1.0, 3.0)
    print("release  r[kPa/SLPM]  " + "  ".join(f"hold {h:g} s" for h in holds))
    from tqdm import tqdm

    bar = tqdm(total=2 * len(depths) * len(holds), desc="pinch grid", file=sys.stderr, disable=not sys.stderr.isatty())
    for gradual in (False, True):
        for depth in depths:
            cells = []
            for h in holds:
                cells.append(f"{regulating_count(depth, h, gradual)}/3".rjust(len(f"hold {h:g} s")))
                bar.update(1)
            bar.write(f"{'gradual' if gradual else 'abrupt ':7}  {depth:11g}  " + "  ".join(cells), file=sys.stdout)
    bar.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

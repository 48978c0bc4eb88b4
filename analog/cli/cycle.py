"""``analog analyze cycle CIRCUIT``: the periodic orbit of any circuit or scene by shooting.

CIRCUIT is what ``analog simulate`` takes: a built-in scene, a scene ``.toml`` or a ``.cir``
netlist. A transient from the scene's start (``--duration``, default the scene's) gives the
guess; shooting on the compiled kernel refines it (``analysis.periodic_orbit``). Printed:
period, Floquet multipliers and stability, and per valve when it opens and for how long. Exit
status 0 when a cycle is found, 1 when not (the message says why: the transient settles,
Newton does not converge), 2 for bad input.
"""

from __future__ import annotations

from pathlib import Path

from analog.cli.common import nonneg, positive


def register(what) -> None:
    """Add ``cycle`` to the ``analog analyze`` sub-parsers."""
    p = what.add_parser(
        "cycle",
        help="the periodic orbit of any circuit or scene by shooting: period, Floquet "
        "multipliers, when each valve opens",
    )
    p.add_argument("circuit", help="a built-in scene, a scene .toml or a .cir netlist")
    p.add_argument(
        "--valve",
        default=None,
        help="the valve whose opening carries the section and is phase zero (default: the one that "
        "opens the fewest times per period)",
    )
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        metavar="S",
        help="length of the transient that gives the guess, s (default the scene's duration)",
    )
    p.add_argument(
        "--at",
        type=nonneg,
        default=None,
        metavar="T",
        help="freeze the inputs at T s (default: at the transient's end)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--out", default=None, help="folder for cycle.json")
    p.set_defaults(func=cmd_cycle)


def _mult(z: complex) -> str:
    return f"{z.real:.6g}" + (f"{z.imag:+.3g}j" if abs(z.imag) > 0 else "")


def cycle_text(title: str, orbit) -> str:
    """The orbit as text: period, multipliers, stability, the timing table."""
    if orbit.status != "ok":
        return f"{title}: no periodic orbit ({orbit.status}): {orbit.message}"
    sec = orbit.section
    lines = [
        f"{title}: periodic orbit, {orbit.message}",
        f"  period {orbit.period_s:.9g} s (transient's estimate {orbit.transient_period_s:.6g} s); section: "
        f"{sec.valve}'s dome rising through {sec.level_mm:.4g} mm",
        "  Floquet multipliers: "
        + (", ".join(_mult(z) for z in orbit.multipliers) or "none")
        + f" -> {'stable' if orbit.stable else 'unstable'}",
        f"  trivial multiplier {_mult(orbit.trivial_multiplier)} (|mu - 1| = "
        f"{abs(orbit.trivial_multiplier - 1):.2g}); finite-difference error {orbit.multiplier_error:.2g} (step "
        f"{orbit.fd_rel_step:.0e})",
        f"  residual {orbit.residual:.2g} (kPa, mm); {orbit.kernel_runs} kernel runs, "
        f"{orbit.kernel_steps} steps, {orbit.wall_s:.2f} s",
        "  state at the section: "
        + "  ".join(f"{n} = {v:.5g} {'kPa' if n.startswith('p(') else 'mm'}" for n, v in orbit.state.items()),
        f"  timing (phase 0: {orbit.timing.reference} opens, {orbit.timing.t_zero_s:.6g} s after the section):",
        f"    {'valve':<12} {'openings':>8}  opens at s (fraction of the period) / open for s",
    ]
    for v in orbit.timing.valves:
        if not v.opens_at_s:
            lines.append(f"    {v.valve:<12} {0:>8}  {v.state}")
            continue
        when = "; ".join(
            f"{a:.6g} ({f:.4f}) / {d:.6g}" for a, f, d in zip(v.opens_at_s, v.opens_at_fraction, v.open_for_s)
        )
        lines.append(f"    {v.valve:<12} {v.openings:>8}  {when}")
    for pair, lag in orbit.timing.lags_s.items():
        a, b = pair.split("->")
        lines.append(f"    {b} opens {lag:.6g} s after {a} last opened")
    lines.append(f"    {'node':<12} {'p min kPa':>10} {'p max kPa':>10} {'max at s':>10}")
    for n in orbit.timing.nodes:
        lines.append(f"    {n.node:<12} {n.p_min_kpa:>10.4f} {n.p_max_kpa:>10.4f} {n.max_at_s:>10.5g}")
    return "\n".join(lines)


def cmd_cycle(args) -> int:
    """Find the circuit's periodic orbit; print text or JSON (and write cycle.json with --out)."""
    from analog.analysis.periodic_orbit import periodic_orbit
    from analog.cli.scenes import load_target

    scene = load_target(args.circuit)
    duration = scene.duration_s if args.duration is None else args.duration
    orbit = periodic_orbit(scene.circuit, transient_s=duration, t_inputs_s=args.at, valve=args.valve)
    payload = {"circuit": scene.name, "source": scene.source, **orbit.as_dict()}
    from analog.results.files import to_json, write_atomic

    text = to_json(payload)  # a failed orbit has NaN fields: null in JSON
    if args.out:  # written whole or not at all
        Path(args.out).mkdir(parents=True, exist_ok=True)
        write_atomic(Path(args.out) / "cycle.json", text + "\n")
    print(text if args.json else cycle_text(scene.name, orbit))
    return 0 if orbit.status == "ok" else 1

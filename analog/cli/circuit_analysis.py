"""``analog analyze equilibria|stability CIRCUIT``: the steady states of any circuit or scene.

CIRCUIT is what ``analog simulate`` takes: a built-in scene, a scene ``.toml`` or a ``.cir``
netlist. The steady states are those of the scene's inputs at its end (or at ``--at T``), on
every valve branch combination (``analysis.circuit_equilibria``); the scene's transient from
its start runs in ``--backend`` (scipy by default, or compiled) to say where it ends
(``analysis.circuit_settling``). ``equilibria`` lists the steady states, ``stability`` adds
their eigenvalues; the JSON is the same for both.
"""

from __future__ import annotations

from analog.cli.common import MODEL_FLAGS, SOLVER_FLAGS, nonneg, refuse

#: the flags of ``analyze equilibria|stability`` that apply only to a CIRCUIT
CIRCUIT_FLAGS = ("backend", "at", "confirm")
#: the single valve's flags that a CIRCUIT does not take (``--duration`` it does: the transient's length)
NOT_FOR_CIRCUIT = tuple(f for f in MODEL_FLAGS if f != "duration") + SOLVER_FLAGS + ("psi", "cycle_rtol")


def add_circuit_analysis(what, name: str, help_text: str, func) -> None:
    """Add ``analyze NAME`` (``equilibria`` or ``stability``): the single valve's analysis flags,
    then the optional CIRCUIT and its flags; ``func`` runs it."""
    from analog.cli.analyze.common import add_analysis_args

    p = what.add_parser(name, help=help_text)
    add_analysis_args(p)
    add_circuit_args(p)
    p.set_defaults(func=func)


def add_circuit_args(p) -> None:
    """The optional CIRCUIT and its flags, on ``analyze equilibria`` and ``analyze stability``."""
    from analog.backends.registry import supporting  # the back ends integrating the assembled ODE

    p.add_argument(
        "circuit",
        nargs="?",
        default=None,
        help="optional: a built-in scene, a scene .toml or a .cir netlist: the steady states of "
        "that circuit at its final inputs instead of the single valve (model flags refused; "
        "--duration sets the transient's length, default the scene's)",
    )
    g = p.add_argument_group("circuit (with CIRCUIT only)")
    g.add_argument(
        "--backend",
        choices=supporting("assembled_ode"),
        default="scipy",
        help="back end of the transient from the scene's start (default scipy)",
    )
    g.add_argument(
        "--at", type=nonneg, default=None, metavar="T", help="freeze the inputs at T s instead of the transient's end"
    )
    g.add_argument(
        "--confirm",
        action="store_true",
        help="also start a transient beside each stable steady state: it must end there",
    )


def refuse_circuit_flags(args) -> None:
    """The single valve's analysis: the CIRCUIT-only flags are refused, not ignored."""
    refuse(getattr(args, "given", set()) & set(CIRCUIT_FLAGS), "without a CIRCUIT (they concern its transient)")


def _fmt_state(name: str, value: float) -> str:
    unit = "kPa" if name.startswith("p(") else "mm"
    return f"{name} = {value:.4f} {unit}"


def _branches(valves, branches) -> str:
    return ", ".join(f"{n} {b}" for n, b in zip(valves, branches)) or "no valves"


def _eig_text(ev) -> str:
    return ", ".join(f"{z.real:.4g}" + (f"{z.imag:+.4g}j" if z.imag else "") for z in ev)


def circuit_text(title: str, res, eigenvalues: bool) -> str:
    """The analysis as text: per combination what was found, each steady state with its kind,
    valve modes (and with ``eigenvalues`` its eigenvalues, 1/s), then where the transient ends."""
    v = res.valve_names
    lines = [
        f"{title}: steady states at the inputs of t = {res.t_inputs_s:g} s "
        f"({len(res.states)} found over {len(res.combinations)} branch combinations of "
        f"{', '.join(v) or 'no valves'})"
    ]
    for c in res.combinations:
        if c.n_found == 0:
            lines.append(f"  [{_branches(v, c.branches)}]: none ({c.n_guesses} guesses)")
    for i, s in enumerate(res.states):
        modes = ", ".join(f"{n} {m}" for n, m in zip(v, s.modes))
        lines.append(
            f"  #{i} [{_branches(v, s.branches)}] {s.kind}, {'stable' if s.stable else 'unstable'}; modes: {modes}"
        )
        lines.append("     " + "  ".join(_fmt_state(n, y) for n, y in zip(res.state_names, s.y)))
        if eigenvalues:
            lines.append(f"     eigenvalues (1/s): {_eig_text(s.eigenvalues)}")
    if not any(s.stable for s in res.states):
        lines.append("  no stable steady state found")
    lines.append(transient_line(res))
    for b in res.beside:
        where = "there" if b.verdict == "at" else ("on a cycle" if b.verdict == "oscillation" else "elsewhere")
        lines.append(
            f"  from beside #{b.nearest}: ends {where} ({b.distance_kpa:.2g} kPa, {b.distance_mm:.2g} mm "
            f"from it); modes " + ", ".join(f"{n} {m}" for n, m in zip(v, b.modes))
        )
    lines.append(f"note: {res.note}")
    return "\n".join(lines)


def transient_line(res) -> str:
    """One line: where the transient from the start ends."""
    tr, v = res.transient, res.valve_names
    head = f"{tr.backend} transient of {tr.duration_s:g} s from the start: "
    if tr.verdict == "failed":
        return head + f"failed ({tr.message})"
    modes = ", ".join(f"{n} {m}" for n, m in zip(v, tr.modes))
    near = (
        ""
        if tr.nearest is None
        else f"; nearest steady state #{tr.nearest} at {tr.distance_kpa:.3g} kPa / {tr.distance_mm:.3g} mm"
    )
    if tr.verdict == "at":
        return head + (
            f"ends at steady state #{tr.nearest} ({tr.distance_kpa:.2g} kPa, {tr.distance_mm:.2g} mm); modes {modes}"
        )
    if tr.verdict == "oscillation":
        return head + f"ends on a cycle (oscillation), at no steady state; modes {modes}{near}"
    return head + f"ends at no steady state found; modes {modes}{near}"


def cmd_circuit(args, eigenvalues: bool, emit) -> int:
    """``analyze equilibria|stability CIRCUIT``: analyse the circuit, print text or JSON."""
    from analog.analysis.circuit_settling import analyse_circuit
    from analog.cli.scenes import load_target

    refuse(
        getattr(args, "given", set()) & set(NOT_FOR_CIRCUIT),
        "to a CIRCUIT (the scene sets its circuit and solver; --duration, --backend, --at, --confirm apply)",
    )
    scene = load_target(args.circuit)
    duration = args.duration if "duration" in getattr(args, "given", set()) else scene.duration_s
    res = analyse_circuit(
        scene.circuit,
        duration,
        args.at,
        args.backend,
        scene.settings_of("scipy"),
        scene.settings_of("compiled"),
        confirm=args.confirm,
    )
    payload = {"circuit": scene.name, "source": scene.source, **res.as_dict()}
    return emit(
        args, payload, circuit_text(scene.name, res, eigenvalues), None, "stability" if eigenvalues else "equilibria"
    )

"""The ``X`` lines of a hand-written netlist (``reader``): instances of the subcircuits of
valve.lib and elements.lib, read into element specs, and the elements built from them."""

from __future__ import annotations

import re

from analog.model.params import C0_DEFAULT, ParameterError, ValveParams, preset
from analog.circuit.elements.restrictions import DEFAULT_SQEPS
from analog.backends.spice.library import gas_orifice_name
from analog.model.compressible import ORIFICE_GAS_LAWS
from analog.circuit.elements import KINDS
from analog.scenes.spice_numbers import NetlistError
from analog.scenes.netlist_tokens import FIELD_OF, Capacitor, element_name, node_name, subckt_params

#: the orifice subcircuits of elements.lib and their gas laws (``library.gas_orifice_name``)
ORIFICE_GAS = {gas_orifice_name(g): g for g in ORIFICE_GAS_LAWS}


VALVE_SUBCKT = re.compile(r"^valve_(initial|modified)(_bctl)?(_push)?(_vent)?$")


def read_instance(tokens, n, where, used, specs, control_nodes, caps) -> None:
    """An ``X`` line: the instance of a library subcircuit becomes an element spec appended to
    ``specs``, with its control nodes and its capacitances (a bellows') recorded."""
    sub_idx = next(
        (
            i
            for i, t in enumerate(tokens[1:], start=1)
            if "=" not in t
            and (
                t.lower() in (*ORIFICE_GAS, "pinch_linear", "pinch_orifice", "bellows") or VALVE_SUBCKT.match(t.lower())
            )
        ),
        None,
    )
    if sub_idx is None:
        raise NetlistError(f"{where}: {tokens[0]} uses no subcircuit of valve.lib / elements.lib")
    sub = tokens[sub_idx].lower()
    nodes = [node_name(t, where) for t in tokens[1:sub_idx]]
    params = subckt_params(tokens[sub_idx + 1 :], where)
    name = element_name(tokens[0], used, where)

    def expect(n_nodes, allowed):
        if len(nodes) != n_nodes:
            raise NetlistError(f"{where}: {sub} takes {n_nodes} nodes, got {len(nodes)}")
        bad = sorted(set(params) - set(allowed))
        if bad:
            raise NetlistError(f"{where}: {sub} has no parameter(s) {bad}")

    if sub in ORIFICE_GAS:
        gas = ORIFICE_GAS[sub]
        expect(2, ("r", "sqeps") + (("bcrit",) if gas == "choked" else ()))
        spec = {
            "name": name,
            "a": nodes[0],
            "b": nodes[1],
            "r": params.get("r", 1.0),
            "sqrt_eps_kpa": params.get("sqeps", DEFAULT_SQEPS),
            "gas": gas,
        }
        if "bcrit" in params:
            spec["critical_ratio"] = params["bcrit"]
        specs.append(("orifice", spec))
    elif sub.startswith("pinch_"):
        expect(3, ("sqeps",))
        control_nodes[nodes[2]] = (name, "r")
        specs.append(
            (
                "pinch",
                {
                    "name": name,
                    "a": nodes[0],
                    "b": nodes[1],
                    "ctl": nodes[2],
                    "law": sub[len("pinch_") :],
                    "sqrt_eps_kpa": params.get("sqeps", DEFAULT_SQEPS),
                },
            )
        )
    elif sub == "bellows":
        expect(1, ("c0", "c1", "p0"))
        c0, c1 = params.get("c0", C0_DEFAULT), params.get("c1", 0.0)
        # its start is p0 (the library's default 0): ic= of its own capacitor, inside the subcircuit
        caps.setdefault(nodes[0], []).append(Capacitor(tokens[0], n, c0, params.get("p0", 0.0), True, c1))
        specs.append(("bellows", {"name": name, "node": nodes[0], "c0": c0, "c1": c1}))
    else:
        valve_match = VALVE_SUBCKT.match(sub)
        assert valve_match is not None  # the subcircuit was found as one of these names
        model, bctl, push, vent = valve_match.groups()
        n_ports = 2 - bool(vent) + bool(bctl) + 2 * bool(push)
        known = set(FIELD_OF) | {"x0"}
        expect(n_ports, known)
        overrides = {FIELD_OF[k]: v for k, v in params.items() if k != "x0"}
        try:
            valve: ValveParams = preset(model, **overrides)
        except ParameterError as exc:
            raise NetlistError(f"{where}: {exc}") from None
        if vent:  # the _vent form's outlet is node 0
            nodes.insert(1, node_name("0", where))
        spec = {
            "name": name,
            "inlet": nodes[0],
            "outlet": nodes[1],
            "valve": valve,
            "x0_mm": params.get("x0"),
            "token": tokens[0].lower(),
        }  # the name its dome has in the user's .meas: v(<token>.dome)
        rest = nodes[2:]
        if bctl:
            spec["bctl"] = rest.pop(0)
            control_nodes[spec["bctl"]] = (name, "damping")
        if push:
            spec["pgain"], spec["ptarget"] = rest.pop(0), rest.pop(0)
            control_nodes[spec["pgain"]] = (name, "push gain")
            control_nodes[spec["ptarget"]] = (name, "push target")
        specs.append(("valve", spec))


def build_element(kind: str, spec: dict, controls: dict):
    """The element of ``kind`` from the registry, its fields from ``spec``; control nodes
    (a pinch's r, a valve's damping and push ports) become the profiles their sources drive."""
    cls = KINDS[kind]
    fields = {f.name for f in cls.FIELDS}
    values = {k: v for k, v in spec.items() if k in fields}
    if kind == "pinch":
        values["r_schedule"] = controls[spec["ctl"]]
    if kind == "valve":
        for port, field_name in (("bctl", "damping"), ("pgain", "push_gain"), ("ptarget", "push_target")):
            values[field_name] = controls.get(spec.get(port))
    return cls(spec["name"], **values)

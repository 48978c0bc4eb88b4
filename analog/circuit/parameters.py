"""Parameters of a circuit by name: ``<element>__<field>`` (as sweeps of scenes spell them).

A parameter is a number field of one element (a chamber's ``c``, an orifice's conductance, a
flow source's ``q_slpm``), or a field of a valve's ``ValveParams`` (``v1__damping``,
``v1__psi_per_mm``; the single valve's aliases such as ``psi`` work after the separator). The
circuit's laws carry each such number as one positional constant labelled
``<element>.<field>`` (``circuit.symbols``), so the analysis can vary it without rebuilding the
laws. An input that varies over time is held at the value asked for (``with_value`` makes it a
constant profile): a steady state or a cycle is one of frozen inputs.
"""

from __future__ import annotations

from dataclasses import fields, replace

from analog.circuit.circuit import Circuit
from analog.circuit.elements import Element, Valve
from analog.circuit.profiles import Profile
from analog.model.params import ParameterError, ValveParams
from analog.model.vocabulary import ALIASES

#: Between the element's name and the field's in a parameter name.
SEP = "__"
_VALVE_PARAM_FIELDS = {f.name for f in fields(ValveParams)}


def split_name(circuit: Circuit, name: str, flag: str = "param") -> tuple[str, str]:
    """(element, field) of a parameter name ``<element>__<field>``, checked against the
    circuit's elements and the element's number fields; the message lists what exists."""
    element, sep, fld = name.partition(SEP)
    if not sep or not element or not fld:
        raise ParameterError(f"{flag}: expected ELEMENT{SEP}FIELD (e.g. {_example(circuit)}), got {name!r}")
    names = [e.name for e in circuit.elements]
    if element not in names:
        raise ParameterError(f"{flag}: the circuit has no element {element!r} (elements: {', '.join(names)})")
    e = circuit.element(element)
    known = number_fields(e)
    fld = ALIASES.get(fld, fld) if isinstance(e, Valve) else fld
    if fld not in known:
        raise ParameterError(f"{flag}: {element} has no number field {fld!r}; fields: {', '.join(known)}")
    return element, fld


def _example(circuit: Circuit) -> str:
    valves = circuit.valves
    return f"{valves[0].name}{SEP}damping" if valves else f"{circuit.elements[0].name}{SEP}..."


def number_fields(element) -> list[str]:
    """The fields of ``element`` that a parameter can set: its number and profile fields and,
    for a valve, its ValveParams fields that are set (numbers)."""
    out = []
    for spec in element.FIELDS:
        value = getattr(element, spec.name, None)
        if spec.unit == "node" or isinstance(value, ValveParams):
            continue
        if isinstance(value, (int, float, Profile)) and not isinstance(value, bool):
            out.append(spec.name)
    if isinstance(element, Valve):
        out += [f for f in sorted(_VALVE_PARAM_FIELDS) if getattr(element.valve, f) is not None and f not in out]
    return out


def label_of(circuit: Circuit, name: str, flag: str = "param") -> str:
    """The constant's label (``element.field``) that parameter ``name`` sets in the laws;
    refused when the circuit's laws do not use it (a field that changes nothing)."""
    element, fld = split_name(circuit, name, flag)
    label = f"{element}.{fld}"
    constant = with_value(circuit, name, value_of(circuit, name))
    if label not in constant.symbols_and_laws[0].constant_labels:
        raise ParameterError(f"{flag}: {name} does not enter the circuit's laws (nothing to vary)")
    return label


def value_of(circuit: Circuit, name: str, t_s: float = 0.0) -> float:
    """The parameter's value in ``circuit`` (an input over time: its value at ``t_s``)."""
    element, fld = split_name(circuit, name)
    e = circuit.element(element)
    if isinstance(e, Valve) and fld in _VALVE_PARAM_FIELDS and not (fld == "damping" and e.damping is not None):
        return float(getattr(e.valve, fld))
    value = getattr(e, fld)
    return float(value(t_s)) if isinstance(value, Profile) else float(value)


def with_value(circuit: Circuit, name: str, value: float) -> Circuit:
    """A copy of ``circuit`` with parameter ``name`` set to ``value`` (validated by its
    element; an input over time becomes the constant ``value``)."""
    element, fld = split_name(circuit, name)
    e = circuit.element(element)
    new: Element
    if isinstance(e, Valve) and fld == "damping" and e.damping is not None:
        new = replace(e, damping=Profile.constant(value))
    elif isinstance(e, Valve) and fld in _VALVE_PARAM_FIELDS:
        new = replace(e, valve=e.valve.with_overrides(**{fld: value}))
    else:
        old = getattr(e, fld)
        new = replace(e, **{fld: Profile.constant(value) if isinstance(old, Profile) else value})
    return replace(circuit, elements=tuple(new if x.name == element else x for x in circuit.elements))

"""Each element kind declares its fields once, as dataclass fields carrying unit, meaning and
role: ``FIELDS`` and ``NODE_ROLES`` are derived from them, so they cannot disagree with what
the class takes."""

import dataclasses

import pytest

from analog.circuit.elements import KINDS, Custom
from analog.circuit.elements.base import REQUIRED, ROLES, FieldSpec, node_field, param


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_fields_are_the_dataclass_fields_with_their_defaults(kind):
    cls = KINDS[kind]
    own = [f for f in dataclasses.fields(cls) if f.name != "name"]
    assert [f.name for f in cls.FIELDS] == [f.name for f in own]
    for spec, f in zip(cls.FIELDS, own):
        if f.default is not dataclasses.MISSING:
            assert spec.default == f.default and type(spec.default) is type(f.default), spec
        elif f.default_factory is not dataclasses.MISSING:
            assert spec.default == f.default_factory(), spec
        else:
            assert spec.required, spec
        assert spec.doc and spec.role in ROLES and spec.unit == f.metadata["unit"]
    assert cls.NODE_ROLES == tuple(f.name for f in cls.FIELDS if f.unit == "node")
    assert all(f.role == "node" for f in cls.FIELDS if f.name in cls.NODE_ROLES)


def test_a_default_table_is_one_value_and_not_shared():
    assert Custom.FIELDS[-1] == FieldSpec("params", "table", "parameters of the law, name = number", {}, "table")
    a, b = Custom("a", "n", "atm", "k * dp", {"k": 1.0}), Custom("b", "n", "atm", "dp")
    assert a.params == (("k", 1.0),) and b.params == () and Custom("c", "n", "atm", "dp").params == ()


def test_a_kind_declared_with_a_bare_field_is_refused_where_its_fields_are_read():
    from analog.circuit.elements.base import Element

    @dataclasses.dataclass(frozen=True)
    class Half(Element):
        KIND = "half"
        name: str
        a: str = node_field(help="one end")
        g: float = 1.0  # no unit, no meaning

    with pytest.raises(TypeError, match=r"Half\.g: declare it with param"):
        _ = Half.FIELDS


def test_param_takes_the_role_from_the_unit_and_refuses_an_unknown_role():
    @dataclasses.dataclass(frozen=True)
    class Probe:
        n: str = node_field(help="n")
        q: object = param(unit="SLPM profile", help="q")
        x: float = param(unit="kPa", help="x")
        f: bool = param(False, unit="true/false", help="f")

    from analog.circuit.elements.base import field_specs

    assert [(s.role, s.default is REQUIRED) for s in field_specs(Probe)] == [
        ("node", True),
        ("profile", True),
        ("number", True),
        ("flag", False),
    ]
    with pytest.raises(ValueError, match="role 'colour'"):
        param(1.0, help="h", role="colour")

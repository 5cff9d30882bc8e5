"""The firmware data types: the descriptor-based ``__init__`` (`sitl.firmware.types._fast_init`)
takes the same arguments and stores the same values as the dataclass ``__init__`` it replaces."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from sitl.firmware import types

CLASSES = [c for c in vars(types).values()
           if isinstance(c, type) and dataclasses.is_dataclass(c) and c.__module__ == types.__name__]


def test_every_dataclass_has_the_fast_init():
    assert {c.__name__ for c in CLASSES} >= {"Vec3", "Attitude", "Quaternion", "SetpointMode", "Setpoint",
                                              "State", "Baro", "Sensors", "Control"}
    for cls in CLASSES:
        assert cls.__init__ is not cls._dataclass_init


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_same_signature_and_values(cls):
    fast, ref = inspect.signature(cls.__init__), inspect.signature(cls._dataclass_init)
    assert [(p.name, p.kind, p.default) for p in fast.parameters.values()] == \
           [(p.name, p.kind, p.default) for p in ref.parameters.values()]
    names = [f.name for f in dataclasses.fields(cls)]
    values = [object() for _ in names]  # distinct markers: every slot gets its own argument

    def built(init, *args, **kw):
        obj = object.__new__(cls)
        init(obj, *args, **kw)
        return [getattr(obj, n) for n in names]

    assert built(cls.__init__) == built(cls._dataclass_init)  # all defaults
    assert built(cls.__init__, *values) == built(cls._dataclass_init, *values) == values
    kw = dict(zip(names, values, strict=True))
    assert built(cls.__init__, **kw) == values
    with pytest.raises(TypeError):
        cls(*values, object())  # one positional too many
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(cls(), names[0], 1)

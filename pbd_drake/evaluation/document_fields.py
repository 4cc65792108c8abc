"""Typed, frozen views of JSON documents: one converter from a parsed JSON object to a dataclass.

:func:`parse` reads a :func:`dataclasses.dataclass` from a dict by its fields' annotations:

- ``int``, ``float``, ``str``, ``bool``: a JSON value of that kind (an ``int`` field takes an
  integral float, ``3.0``; a ``float`` field takes an integer); NumPy scalars count as numbers,
  since in-memory documents carry them. Numbers are kept as given (not converted), so that
  text formatted from them is the same as from the document;
- ``X | None``: ``null`` or an ``X``; ``X | Y``: the first that fits;
- ``tuple[X, ...]`` (any length) and ``tuple[X, Y]`` (that length): a JSON list (or tuple);
- ``Mapping[str, X]``: a JSON object, its keys kept as they are (in-memory documents key some
  objects by integers), each value an ``X``; a bare ``dict``: any object; ``Any``: anything;
- a dataclass: a JSON object, read the same way.

A field with a default is an optional key (absent: the default); one without is required. Keys
the dataclass does not name are ignored. A field marked ``derived()`` is not read from the
document: the class's ``derive(doc)`` computes it from the (already checked) object. A class may
also check relations between its fields in ``check(at)``. Every failure is an
:class:`~pbd_drake.errors.InputError` naming the document (``source``) and the dotted path of
the field (``identification.true_constraints``, ``presets.time.path[2]``).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

from ..errors import InputError

T = TypeVar("T")

_INTS = (int, np.integer)
_NUMBERS = (int, float, np.integer, np.floating)
_BOOLS = (bool, np.bool_)
_NAMES = {int: "an integer", float: "a number", str: "a string", bool: "true or false", dict: "an object"}


def derived(default: Any = None) -> Any:
    """A field computed by its class's ``derive(doc)``, not read from the document."""
    return dataclasses.field(default=default, metadata={"derived": True})


def fail(message: str, source: str, at: str) -> typing.NoReturn:
    raise InputError(message, source=source, field=at or None)


def _kind(value) -> str:
    return "null" if value is None else type(value).__name__


def _name(tp) -> str:
    if dataclasses.is_dataclass(tp) or typing.get_origin(tp) in (dict, Mapping):
        return "an object"
    if typing.get_origin(tp) is tuple:
        return "a list"
    return _NAMES.get(tp, str(tp))


def _scalar(tp, value, source: str, at: str):
    if tp is bool:
        ok = isinstance(value, _BOOLS)
    elif tp is int:
        ok = (isinstance(value, _INTS) and not isinstance(value, _BOOLS)) or (
            isinstance(value, (float, np.floating)) and float(value).is_integer())
    elif tp is float:
        ok = isinstance(value, _NUMBERS) and not isinstance(value, _BOOLS)
    else:   # str, dict
        ok = isinstance(value, tp)
    if not ok:
        fail(f"expected {_name(tp)}, got {_kind(value)}", source, at)
    return value


def _union(args, value, source: str, at: str):
    if value is None and type(None) in args:
        return None
    options = [a for a in args if a is not type(None)]
    for tp in options[:-1]:
        try:
            return convert(tp, value, source, at)
        except InputError:
            continue
    if len(options) > 1 and not _fits_shape(options[-1], value):
        fail(f"expected {' or '.join(_name(a) for a in options)}, got {_kind(value)}", source, at)
    return convert(options[-1], value, source, at)


def _fits_shape(tp, value) -> bool:
    origin = typing.get_origin(tp)
    if origin is tuple:
        return isinstance(value, (list, tuple))
    if origin in (dict, Mapping) or dataclasses.is_dataclass(tp):
        return isinstance(value, dict)
    return True


def _sequence(args, value, source: str, at: str) -> tuple:
    if not isinstance(value, (list, tuple)):
        fail(f"expected a list, got {_kind(value)}", source, at)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(convert(args[0], v, source, f"{at}[{i}]") for i, v in enumerate(value))
    if len(value) != len(args):
        fail(f"expected a list of {len(args)}, got {len(value)}", source, at)
    return tuple(convert(tp, v, source, f"{at}[{i}]") for i, (tp, v) in enumerate(zip(args, value, strict=True)))


def convert(tp, value, source: str, at: str):
    """``value`` (from a JSON document) checked against, and read as, the annotation ``tp``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        return _union(args, value, source, at)
    if origin is tuple:
        return _sequence(args, value, source, at)
    if origin in (dict, Mapping):
        if not isinstance(value, dict):
            fail(f"expected an object, got {_kind(value)}", source, at)
        return {k: convert(args[1], v, source, f"{at}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        return parse(tp, value, source, at)
    return _scalar(tp, value, source, at)


def parse(cls: type[T], doc, source: str, at: str = "") -> T:
    """The dataclass ``cls`` read from the JSON object ``doc`` (found at the dotted path ``at``
    inside the document ``source``); an :class:`InputError` for a missing or mistyped field."""
    if not isinstance(doc, dict):
        fail(f"expected an object, got {_kind(doc)}", source, at)
    hints = typing.get_type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get("derived"):
            continue
        where = f"{at}.{f.name}" if at else f.name
        if f.name in doc:
            values[f.name] = convert(hints[f.name], doc[f.name], source, where)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            fail("missing", source, where)
    obj = cls(**values)
    if hasattr(obj, "derive"):
        obj = dataclasses.replace(obj, **obj.derive(doc))
    if hasattr(obj, "check"):
        obj.check(source, at)
    return obj

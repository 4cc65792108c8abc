"""A recording's ``metadata`` member: its fields, and reading them back with every one typed.

The member is a JSON object (strict JSON, :func:`pbd_drake.jsonfile.parse_json`) of the fields
of :class:`RecordingMetadata`; :func:`read_metadata` refuses a missing required field, an unknown
one, a wrong type or a value out of range, naming the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .. import jsonfile
from ..errors import InputError
from ..inputs import finite_float, integer
from .recording_checks import fail_field, short_text


@dataclass
class RecordingMetadata:
    """What a recording says about itself. ``None`` where unknown (e.g. imported data)."""

    name: str
    strategy: list[str] = field(default_factory=list)
    loops: list[str] = field(default_factory=list)
    seed: int | None = None
    sample_rate_hz: float | None = None
    pose_noise: list[float] | None = None
    wrench_noise: list[float] | None = None
    pm_debounce: int | None = None
    geometry_sha256: str | None = None
    geometry_name: str | None = None
    incomplete: bool = False
    free_state: int = 2
    goal_state: int = 1
    source: str = ""


def _strings(value, path, where: str) -> None:
    for i, item in enumerate(value):
        if not isinstance(item, str):
            fail_field(path, f"{where}[{i}]", f"expected a string, got {type(item).__name__}")


def _noise(width: int):
    """The check of a list of ``width`` non-negative noise levels (``None``: not known)."""
    def check(value, path, where: str) -> None:
        if value is None:
            return
        if len(value) != width:
            fail_field(path, where, f"expected {width} numbers, got {len(value)}")
        for i, item in enumerate(value):
            finite_float(item, source=path, field=f"{where}[{i}]", lo=0.0)
    return check


def _rate(value, path, where: str) -> None:
    if value is not None:
        finite_float(value, source=path, field=where, lo=0.0, lo_open=True)


def _debounce(value, path, where: str) -> None:
    if value is not None:
        integer(value, source=path, field=where, lo=0)


#: Field → (the JSON types it may have, the check of its value or ``None``). ``bool`` counts only
#: where it is listed (JSON's true is not a number here).
FIELD_CHECKS = {
    "name": ((str,), None), "strategy": ((list,), _strings), "loops": ((list,), _strings),
    "seed": ((int, type(None)), None), "sample_rate_hz": ((int, float, type(None)), _rate),
    "pose_noise": ((list, type(None)), _noise(4)), "wrench_noise": ((list, type(None)), _noise(3)),
    "pm_debounce": ((int, type(None)), _debounce), "geometry_sha256": ((str, type(None)), None),
    "geometry_name": ((str, type(None)), None), "incomplete": ((bool,), None), "free_state": ((int,), None),
    "goal_state": ((int,), None), "source": ((str,), None),
}
REQUIRED = ("name", "incomplete", "free_state", "goal_state")
assert set(FIELD_CHECKS) == {f.name for f in fields(RecordingMetadata)}


def read_metadata(raw: np.ndarray, path) -> RecordingMetadata:
    """The ``metadata`` member: strict JSON (:func:`pbd_drake.jsonfile.parse_json`), every field typed
    and checked (:data:`FIELD_CHECKS`), the :data:`REQUIRED` ones present."""
    if raw.shape != () or raw.dtype.kind != "U":
        fail_field(path, "metadata", f"expected a JSON string, got a {raw.dtype} array of shape {raw.shape}")
    try:
        raw_meta = jsonfile.parse_json(str(raw[()]), path)
    except InputError as exc:
        raise InputError(exc.message, source=path, field="metadata") from None
    if not isinstance(raw_meta, dict):
        fail_field(path, "metadata", "expected a JSON object")
    for key in REQUIRED:
        if key not in raw_meta:
            fail_field(path, f"metadata.{key}", "missing field")
    for key, value in raw_meta.items():
        where = f"metadata.{short_text(key, 40)}"
        if key not in FIELD_CHECKS:
            fail_field(path, where, "unknown field")
        types, check = FIELD_CHECKS[key]
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            fail_field(path, where, f"wrong type {type(value).__name__}")
        if check is not None:
            check(value, path, where)
    return RecordingMetadata(**raw_meta)

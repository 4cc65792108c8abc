"""JSON files the project writes and reads back: atomic writes, one-line errors, versions."""

from __future__ import annotations

import json
from pathlib import Path

from .errors import InputError


def write_json(path: str | Path, document: dict, indent: int | None = None) -> Path:
    """Write ``document`` to ``path`` through a temporary file, so nothing is half-written."""
    return write_text(path, json.dumps(document, indent=indent))


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file (atomic, like :func:`write_json`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def read_json(path: str | Path) -> dict:
    """The JSON document at ``path``, or an :class:`InputError` naming the file."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", source=path) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON ({exc.msg}, line {exc.lineno})", source=path) from None


def check_format(d: dict, fmt: str, schema_version: int, source) -> None:
    """That ``d`` is a ``fmt`` document of a schema version this code reads."""
    if d.get("format") != fmt:
        raise InputError(f"expected {fmt!r}", source=source, field="format")
    version = d.get("schema_version")
    if not isinstance(version, int) or version > schema_version:
        raise InputError(f"schema version {version!r} is not one this pbd_drake reads ({schema_version})",
                         source=source, field="schema_version")

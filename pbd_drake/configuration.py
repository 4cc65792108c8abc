"""Typed configuration trees: dataclasses that Drake's YAML loader reads and writes.

A configuration class is a plain ``@dataclass`` marked :func:`yaml_schema`, whose fields are
numbers, strings, booleans, ``list[float]``, other such classes or ``X | None`` of them
(``pydrake.common.yaml``'s schema rules). The command line loads one from ``--config FILE``
and then ``--config-text YAML`` over it (as Drake's ``hardware_sim`` example does), each
merged into the command's defaults: a document names only what it changes.

::

    config = load_config(ExecutionConfig(), file="cell.yaml", text="{controller: {speed: 0.02}}")
    print(dump_config(config))
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

from .errors import InputError


def yaml_schema(cls):
    """Mark the dataclass ``cls`` as a schema of ``pydrake.common.yaml``.

    The loader reads each field's declared type; a module with ``from __future__ import
    annotations`` declares them as strings, so they are resolved here once. Returns ``cls``."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        f.type = hints[f.name]
    return cls


def load_config(defaults, *, file: str | Path | None = None, text: str | None = None):
    """``defaults`` (a :func:`yaml_schema` dataclass instance, not changed) with the YAML document
    in ``file`` merged into it, then the one in ``text``; either may be ``None``.

    Raises :class:`..errors.InputError` naming the file (or ``--config-text``) for a document that
    does not parse, a field the schema lacks, or a value of the wrong type."""
    from pydrake.common.yaml import yaml_load_typed

    config = defaults
    for source, kwargs in ((file, {"filename": str(file)} if file is not None else None),
                           ("--config-text", {"data": text} if text is not None else None)):
        if kwargs is None:
            continue
        if "filename" in kwargs and not Path(file).is_file():
            raise InputError("no such file", source=file)
        try:
            config = yaml_load_typed(schema=type(defaults), defaults=config, **kwargs)
        except Exception as exc:   # yaml's parser errors, the loader's RuntimeError/ValueError/TypeError
            message = " ".join(str(exc).split())
            raise InputError(f"not a valid {type(defaults).__name__} document: {message}", source=source) from None
    return config


def dump_config(config) -> str:
    """``config`` as the YAML document :func:`load_config` reads back to an equal one (every field
    written, ``null`` for a ``None``: merged into defaults, an absent field would keep the default)."""
    from pydrake.common.yaml import yaml_dump

    return yaml_dump(config_dict(config))


def config_dict(config) -> dict:
    """``config`` as plain JSON-ready data, every field (what a trial file records)."""
    if dataclasses.is_dataclass(config):
        return {f.name: config_dict(getattr(config, f.name)) for f in dataclasses.fields(config)}
    if isinstance(config, (list, tuple)):
        return [config_dict(v) for v in config]
    if isinstance(config, (bool, int, str)) or config is None:
        return config
    return float(config)

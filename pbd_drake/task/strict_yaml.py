"""Reading a YAML document strictly, for the task geometry file (:mod:`.geometry`).

PyYAML's safe loader (no arbitrary objects), refusing duplicate keys and nesting deeper than
:data:`MAX_YAML_DEPTH`; every failure is one :class:`InputError` naming the file and, where
PyYAML says, the line.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ..errors import InputError

#: Deepest nesting of YAML collections read (the schema needs 4).
MAX_YAML_DEPTH = 64


def short_text(text: str, limit: int = 60) -> str:
    """``text`` on one line, at most ``limit`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing duplicate keys and nesting deeper than :data:`MAX_YAML_DEPTH`.

    (The pure-Python loader: its composer is the only recursive part and is bounded here.)
    """

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(None, None, f"nested more than {MAX_YAML_DEPTH} deep",
                                                  self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            first_line: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # `<<: *base` may be overridden by the mapping's own keys
                key = self.construct_object(key_node, deep=True)
                try:
                    seen = key in first_line
                except TypeError:
                    raise yaml.constructor.ConstructorError("while constructing a mapping", node.start_mark,
                                                            "found an unhashable key", key_node.start_mark) from None
                if seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"duplicate key {short_text(repr(key))} (first at line {first_line[key] + 1})",
                        key_node.start_mark)
                first_line[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def load_yaml(path: Path, text: str):
    """The YAML document in ``text``, or an :class:`InputError` naming the file and the line."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # a SafeLoader subclass: no arbitrary objects
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow (a control character, ...)
        line = text[: exc.position].count("\n") + 1
        char = exc.character if isinstance(exc.character, int) else ord(str(exc.character)[:1] or "\0")
        raise InputError(f"not valid YAML (character U+{char:04X} is not allowed)", source=path,
                         field=f"line {line}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise InputError(f"not valid YAML ({short_text(getattr(exc, 'problem', None) or exc, 200)})", source=path,
                         field=where) from None
    except RecursionError:
        raise InputError(f"not valid YAML (nested too deep; at most {MAX_YAML_DEPTH})", source=path) from None
    except (ValueError, OverflowError, TypeError, AttributeError, KeyError, IndexError) as exc:
        # values PyYAML's constructors cannot build: an integer of 5000 digits, a bad !!timestamp, ...
        raise InputError(f"not valid YAML (a value that cannot be read: {short_text(str(exc), 80)})",
                         source=path) from None

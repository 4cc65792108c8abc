"""The report's Markdown: literal names, table cells and tables, and its recurring phrases."""

from __future__ import annotations

import re


def md_path(states) -> str:
    """An event path as its states joined by dashes (``2-5-13-1``)."""
    return "-".join(map(str, states))


def md_event(a) -> str:
    """The state a command is entered from, ``start`` for none."""
    return "start" if a is None else str(a)


_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]<>()#+!|~])")


def md_name(text) -> str:
    """A name from a user's file (a recording's name) as literal Markdown text, on one line."""
    return _MARKDOWN_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def md_cell(value) -> str:
    """A table cell: on one line, with no bare ``|`` to split it."""
    return " ".join(str(value).split()).replace("|", "\\|")


def md_table(header: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(md_cell(c) for c in row) + " |" for row in rows]
    return out


def md_verdict(same: bool) -> str:
    return "as in the thesis" if same else "**differs from the thesis**"

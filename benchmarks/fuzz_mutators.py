"""Mutators of JSON files for fuzzing pbd-drake's loaders, and the valid files to start from.

Every mutator is a plain function ``(data: bytes, rng: numpy.random.Generator) -> bytes``:
byte-level ones (bit flips, truncation, spliced spans, inserted tokens) that know nothing of
JSON, and JSON-aware ones that parse the document, change one value found by a random walk
(drop a key, another JSON type, NaN, 1e400, a huge integer, a wrapping list, deep nesting, ...)
and write it back. A mutator given bytes it cannot parse as JSON returns them unchanged.
:func:`mutate` applies a few at random. The loaders' promise is that whatever comes out loads
cleanly or raises :class:`pbd_drake.errors.InputError`, never another exception.

The tests (tests/test_fuzz_json_loaders.py, which adds this folder to ``sys.path``) and a long
fuzzing campaign use the same functions::

    rng = numpy.random.default_rng(seed)
    data = mutate(seed_bytes, rng)

Seeds: :func:`small_skill` (a learned skill's document cut down to a few points per command, so
that mutations fall on its structure more than on its long arrays) and :func:`trials_document`
(a valid ``evaluate --out`` file for a skill, without running a simulation). The mutators of
recordings, CSV imports and geometry YAML are in ``fuzz_file_mutators.py``.
"""

from __future__ import annotations

import copy
import json
import re

#: Byte strings that are likely to matter to a JSON reader or to the loaders behind it.
TOKENS = (b"NaN", b"Infinity", b"-Infinity", b"1e400", b"-1e400", b"1" * 120, b"-", b"0", b"-1", b"1.5", b"true",
          b"null", b'""', b"[]", b"{}", b"[", b"]", b"{", b"}", b",", b":", b'"', b"\\", b"\\u0000", b"\\ud800",
          b"\xff", b"\xc3", b"\xef\xbb\xbf", b"\x00", b" ", b"\n", b"e", b".")

#: Values a JSON-aware mutator puts in place of another (see :func:`replace_value`).
VALUES = (None, True, False, 0, -1, 1, 2 ** 63, -(2 ** 63) - 1, 10 ** 90, 0.5, -0.5, 1e-320, 1e308, -1e308, "", "x",
          "1", "NaN", [], {}, [0], [[0.0, 0.0, 0.0, 0.0]], {"x": 1})

#: JSON literals :func:`replace_literal` writes as text (json.dumps cannot write them).
LITERALS = ("NaN", "Infinity", "-Infinity", "1e400", "-1e400", "1e-400", "9" * 150, "-0", "0.0", "1E2", "[]", "{}",
            "null", "true", '"0"')

_MARK = "\u2063fuzz-literal\u2063"   # stands for a literal until the document is written


# ----- byte level -------------------------------------------------------------------------

def flip_bits(data: bytes, rng) -> bytes:
    """One to eight random bits flipped."""
    if not data:
        return data
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 9))):
        i = int(rng.integers(len(b)))
        b[i] ^= 1 << int(rng.integers(8))
    return bytes(b)


def replace_bytes(data: bytes, rng) -> bytes:
    """One to four bytes set to random values."""
    if not data:
        return data
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        b[int(rng.integers(len(b)))] = int(rng.integers(256))
    return bytes(b)


def truncate(data: bytes, rng) -> bytes:
    """Cut short anywhere (an interrupted copy)."""
    return data[:int(rng.integers(len(data) + 1))]


def delete_span(data: bytes, rng) -> bytes:
    """A random span (up to 64 bytes) removed."""
    if not data:
        return data
    i = int(rng.integers(len(data)))
    return data[:i] + data[i + int(rng.integers(1, 65)):]


def duplicate_span(data: bytes, rng) -> bytes:
    """A random span (up to 64 bytes) written twice."""
    if not data:
        return data
    i = int(rng.integers(len(data)))
    j = min(len(data), i + int(rng.integers(1, 65)))
    return data[:j] + data[i:j] + data[j:]


def insert_token(data: bytes, rng) -> bytes:
    """One of :data:`TOKENS` inserted at a random place."""
    i = int(rng.integers(len(data) + 1))
    return data[:i] + TOKENS[int(rng.integers(len(TOKENS)))] + data[i:]


_NUMBER = re.compile(rb"-?[0-9]+(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?")


def replace_literal(data: bytes, rng) -> bytes:
    """A number of the text (found by a regular expression, so also inside strings) replaced by one of
    :data:`LITERALS`."""
    found = list(_NUMBER.finditer(data))
    if not found:
        return data
    m = found[int(rng.integers(len(found)))]
    return data[:m.start()] + LITERALS[int(rng.integers(len(LITERALS)))].encode() + data[m.end():]


# ----- JSON aware -------------------------------------------------------------------------

def _load(data: bytes):
    try:
        return json.loads(data.decode("utf-8-sig"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return _UNPARSED


_UNPARSED = object()


def _dump(doc, literal: str | None = None) -> bytes:
    text = json.dumps(doc, allow_nan=True, ensure_ascii=False)
    if literal is not None:
        text = text.replace(json.dumps(_MARK, ensure_ascii=False), literal)
    return text.encode("utf-8", "surrogatepass")   # a lone surrogate (from a \ud800 escape) stays as bytes


def _walk(doc, rng, descend: float = 0.85) -> list:
    """A path (keys and indices) from the root to a random node: at each container, go on into one of
    its children (chosen evenly, so small parts are as likely as long arrays) with probability
    ``descend``."""
    path, node = [], doc
    while isinstance(node, (dict, list)) and node and rng.random() < descend:
        key = list(node)[int(rng.integers(len(node)))] if isinstance(node, dict) else int(rng.integers(len(node)))
        path.append(key)
        node = node[key]
    return path


def _get(doc, path):
    for key in path:
        doc = doc[key]
    return doc


def _put(doc, path, value):
    """``doc`` with the node at ``path`` replaced by ``value`` (the root itself when ``path`` is empty)."""
    if not path:
        return value
    _get(doc, path[:-1])[path[-1]] = value
    return doc


def _json_mutator(change):
    """A bytes mutator from ``change(doc, path, rng) -> (doc, literal or None)`` at a random node."""
    def mutator(data: bytes, rng) -> bytes:
        doc = _load(data)
        if doc is _UNPARSED:
            return data
        doc, literal = change(doc, _walk(doc, rng), rng)
        return _dump(doc, literal)

    mutator.__name__ = change.__name__
    mutator.__doc__ = change.__doc__
    return mutator


@_json_mutator
def drop_key(doc, path, rng):
    """The node removed from its object or list (the root's first key if the walk stopped there)."""
    if not path:
        if isinstance(doc, dict) and doc:
            doc.pop(next(iter(doc)))
        return doc, None
    del _get(doc, path[:-1])[path[-1]]
    return doc, None


@_json_mutator
def replace_value(doc, path, rng):
    """The node replaced by one of :data:`VALUES` (another type, an edge of a range, ...)."""
    return _put(doc, path, copy.deepcopy(VALUES[int(rng.integers(len(VALUES)))])), None


@_json_mutator
def special_number(doc, path, rng):
    """The node replaced by NaN, ±Infinity, 1e400, a 150-digit integer, ... (written as text)."""
    return _put(doc, path, _MARK), LITERALS[int(rng.integers(len(LITERALS)))]


@_json_mutator
def scale_number(doc, path, rng):
    """A number at the node negated, zeroed, made huge or tiny, or given a fraction; others untouched."""
    node = _get(doc, path)
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        return doc, None
    options = (-node, 0, node * 1e12, node * 1e-12, node + 0.5, node - 1, float(node), 1e300 * (node or 1))
    return _put(doc, path, options[int(rng.integers(len(options)))]), None


@_json_mutator
def wrap(doc, path, rng):
    """The node wrapped in a list or an object (the root too: a document in a list)."""
    node = _get(doc, path)
    return _put(doc, path, [node] if rng.random() < 0.5 else {"value": node}), None


@_json_mutator
def nest_deeply(doc, path, rng):
    """The node wrapped in 60 to 80 lists (around the readers' depth limit)."""
    node = _get(doc, path)
    for _ in range(int(rng.integers(60, 81))):
        node = [node]
    return _put(doc, path, node), None


@_json_mutator
def reshape_container(doc, path, rng):
    """A list or object at the node emptied, shortened, given a copy of an item, or reordered."""
    node = _get(doc, path)
    if not isinstance(node, (list, dict)) or not node:
        return doc, None
    items = list(node.items()) if isinstance(node, dict) else list(node)
    k = int(rng.integers(4))
    if k == 0:
        items = []
    elif k == 1:
        items = items[:int(rng.integers(len(items)))]
    elif k == 2:
        i = int(rng.integers(len(items)))
        items.insert(i, copy.deepcopy(items[i]) if isinstance(node, list) else (f"{items[i][0]}~", items[i][1]))
    else:
        items = [items[i] for i in rng.permutation(len(items))]
    return _put(doc, path, dict(items) if isinstance(node, dict) else items), None


@_json_mutator
def add_or_rename_key(doc, path, rng):
    """An object at the node given an unknown key, or one of its keys renamed."""
    node = _get(doc, path)
    if not isinstance(node, dict):
        return doc, None
    if node and rng.random() < 0.5:
        key = list(node)[int(rng.integers(len(node)))]
        node[key + "_"] = node.pop(key)
    else:
        node["unexpected"] = copy.deepcopy(VALUES[int(rng.integers(len(VALUES)))])
    return doc, None


#: Every mutator by name.
MUTATORS = {f.__name__: f for f in (flip_bits, replace_bytes, truncate, delete_span, duplicate_span, insert_token,
                                    replace_literal, drop_key, replace_value, special_number, scale_number, wrap,
                                    nest_deeply, reshape_container, add_or_rename_key)}

#: The JSON-aware ones: their output is still JSON (unless they write a literal JSON forbids).
JSON_MUTATORS = ("drop_key", "replace_value", "special_number", "scale_number", "wrap", "nest_deeply",
                 "reshape_container", "add_or_rename_key")


def mutate(data: bytes, rng, rounds: int | None = None, names=None) -> bytes:
    """``rounds`` (default 1 to 3) mutators chosen at random among ``names`` (default all), applied in turn."""
    names = list(MUTATORS if names is None else names)
    for _ in range(int(rng.integers(1, 4)) if rounds is None else rounds):
        data = MUTATORS[names[int(rng.integers(len(names)))]](data, rng)
    return data


# ----- seeds ------------------------------------------------------------------------------

def small_skill(skill_document: dict, points: int = 4, support: int = 3) -> dict:
    """A learned skill's document with each command cut to its first ``points`` points and each
    constraint's monitor support to ``support`` rows: still a valid skill, and about a hundred
    times smaller, so that mutations fall on its structure rather than on long arrays."""
    d = copy.deepcopy(skill_document)
    for c in d["commands"]["commands"]:
        for key in ("P", "F", "origin", "measured", "projected"):
            c[key] = c[key][:points]
        c["kind"] = c["kind"][:points]
    d["process_monitor"]["support"] = {lab: P[:support] for lab, P in d["process_monitor"]["support"].items()}
    return d


def trials_document(skill_document: dict, trials: int = 2) -> dict:
    """A valid ``pbd_drake.trials`` document (as ``pbd-drake evaluate --out`` writes it) for the skill,
    without a simulation: ``trials`` made-up rows per route, every other one a success, summarised
    by the evaluation's own code."""
    from pbd_drake.commands.evaluate import trials_document as document
    from pbd_drake.evaluation.monte_carlo import PerturbationModel, TrialRow, summarise
    from pbd_drake.learning.skill import Skill

    skill = Skill.from_dict(skill_document)
    model = PerturbationModel()
    rows = []
    for preset in skill.routes:
        path = skill.path(preset).states
        for seed in range(trials):
            won = seed % 2 == 0
            rows.append(TrialRow(preset, seed, "learned", model.sample(seed).to_dict(), won, 30.0 + seed, path,
                                 "goal" if won else f"time-out: 15 s in state {path[1]}", path[-1] if won else path[1],
                                 {"process_monitor": 0.4, "event_path_planner": 0.01, "discrete_event_controller": 0.1,
                                  "hybrid_controller": 0.2}, 5.0))
    summary = {
        "skill": "skill.json", "monitor": "learned", "perturbation": "default", "replan": False, "lift_off_m": 0.003,
        "perturbation_model": model.__dict__ | {"grasp_stiffness": list(model.grasp_stiffness),
                                                "backlash": list(model.backlash)},
        "trials_per_preset": trials, "first_seed": 0, "distinct_paths": len({tuple(r.state_sequence) for r in rows}),
        "runs": len(rows), "wall_time_s": 10.0, "trials_per_minute": 6.0 * len(rows),
        "skill_provenance": {"recordings": skill.provenance.recordings, "parameters": skill.provenance.parameters},
        "presets": {s.preset: s.to_dict() for s in summarise(rows, skill)}}
    return json.loads(json.dumps(document(summary, rows)))

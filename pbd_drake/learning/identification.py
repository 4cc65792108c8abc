"""Constraint identification from PM triples alone (thesis §3.4): generation, numbering, merging.

Input is plain data: per demonstration, the PM's triples ``[state, gl, ct]`` in order (the
first state is the free state). Output: a constraint-label set ``Ω̂`` for every visited state
of every demonstration, with labels such as ``hve-2``.

- **Generation and numbering** (§3.4.1–3.4.2) run together: a gain appends a new label
  ``ct-n`` from the type's counter; a loss removes the one label of its type, or, when the
  state held several of that type and the sequence cannot say which went (an *undecidable*
  loss), removes them all and gives the remaining ones fresh labels (the thesis's
  conservative renumbering). Counters continue across demonstrations with no gap
  (THESIS-NOTES: Table 3.1 starts D2 at ``hve-3``).
- **Merging** (§3.4.3): every two occurrences of one state hold the same true constraints.
  Per type, labels already known to correspond are paired off; if exactly one label of the
  type is left on each side, those two correspond. This repeats until nothing changes, so a
  correspondence found late can settle an earlier ambiguity. Nothing else is guessed, so a
  label never stands for two real constraints (the thesis's text leaves this step open;
  THESIS-NOTES). Each set of corresponding labels is named by its lowest index.

Extra correspondences (from pose data, :mod:`.refinement`) can be fed to :func:`merge`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from numbers import Integral

from ..errors import InputError
from ..task.contact_type import ContactType


@dataclass(frozen=True)
class PMTriple:
    """The PM's report on entering a new state (thesis §3.3)."""

    state: int
    gl: int
    ct: str


@dataclass(frozen=True)
class DemoTriples:
    """One demonstration as the PM saw it.

    ``source``: the file it came from (errors name it, and the demonstration's ``name`` beside
    the triple); ``None`` for plain data, whose errors name ``name``.
    """

    name: str
    triples: tuple[PMTriple, ...]
    free_state: int = 2
    source: str | None = None

    def where(self, i: int) -> dict:
        """``source``/``field`` of an :class:`InputError` about triple ``i``."""
        if self.source is None:
            return {"source": self.name, "field": f"triple {i}"}
        return {"source": self.source, "field": f"triple {i} ({self.name})"}

    def describe(self, i: int) -> str:
        """Triple ``i`` named for another demonstration's error message."""
        return f"{self.source or self.name} triple {i}"


def label_type(label: str) -> str:
    return label.rsplit("-", 1)[0]


def label_index(label: str) -> int:
    return int(label.rsplit("-", 1)[1])


@dataclass
class Renumbering:
    """An undecidable loss: ``old`` labels of one type became ``new`` ones (one fewer)."""

    demo: int
    step: int
    type: str
    old: tuple[str, ...]
    new: tuple[str, ...]


@dataclass
class Numbered:
    """After generation and numbering.

    Attributes
    ----------
    demos : list of DemoTriples
    sets : list of list of frozenset
        ``sets[p][r]``: labels of the ``r``-th state of demonstration ``p`` (``r = 0``: free).
    states : list of list of int
        ``states[p][r]``: the state id.
    gained : dict
        ``(p, r) → label`` created by the gain at step ``r``.
    lost : dict
        ``(p, r) → label`` removed by a decidable loss at step ``r``.
    renumberings : list of Renumbering
    """

    demos: list[DemoTriples]
    sets: list[list[frozenset[str]]]
    states: list[list[int]]
    gained: dict[tuple[int, int], str] = field(default_factory=dict)
    lost: dict[tuple[int, int], str] = field(default_factory=dict)
    renumberings: list[Renumbering] = field(default_factory=list)

    def occurrences(self) -> dict[int, list[tuple[int, int]]]:
        """State id → its ``(demo, step)`` occurrences in the concatenated order ``D_T``."""
        out: dict[int, list[tuple[int, int]]] = {}
        for p, states in enumerate(self.states):
            for r, s in enumerate(states):
                out.setdefault(s, []).append((p, r))
        return out

    def labels(self) -> list[str]:
        seen = {lab for sets in self.sets for s in sets for lab in s}
        return sorted(seen, key=lambda lab: (label_type(lab), label_index(lab)))


def number(demos) -> Numbered:
    """Generation and numbering of every demonstration (see the module docstring).

    Raises
    ------
    InputError
        Naming the demonstration (its file, when it came from one) and the triple's index,
        when a triple contradicts its sequence: a loss of a type the state does not hold, an
        unknown ``gl`` or type, a state that repeats its predecessor, or a state that holds
        other constraint types (or another number of them) than another occurrence of the
        same state; and when there is no demonstration at all.
    """
    demos = list(demos)
    if not demos:
        raise InputError("no demonstrations: identification needs at least one")
    counters: dict[str, int] = {}   # type → its next label number
    sets_all, states_all = [], []
    result = Numbered(demos=demos, sets=sets_all, states=states_all)
    types_of: dict[int, tuple[tuple[str, ...], str]] = {}
    for p, demo in enumerate(demos):
        current: frozenset[str] = frozenset()
        sets, states = [current], [demo.free_state]
        types_of.setdefault(demo.free_state, ((), f"the start of {demo.source or demo.name}"))
        for i, tr in enumerate(demo.triples):
            where = demo.where(i)
            _check_triple(tr, states[-1], where)
            if tr.gl > 0:
                label = _new_labels(counters, tr.ct, 1)[0]
                current = current | {label}
                result.gained[(p, i + 1)] = label
            else:
                current = _lose(current, tr.ct, p, i + 1, counters, result, states[-1], where)
            _check_state(tr, current, types_of, demo, i, where)
            sets.append(current)
            states.append(tr.state)
        sets_all.append(sets)
        states_all.append(states)
    return result


def _check_triple(tr: PMTriple, previous: int, where: dict) -> None:
    """That a triple is well formed: ``gl`` ±1, a constraint type, an integer state other than ``previous``."""
    if isinstance(tr.gl, bool) or tr.gl not in (1, -1):
        raise InputError(f"gl must be +1 or -1, got {tr.gl!r}", **where)
    if not ContactType.known(tr.ct, any_suffix=True):
        raise InputError(f"unknown constraint type {tr.ct!r}", **where)
    if isinstance(tr.state, bool) or not isinstance(tr.state, Integral):
        raise InputError(f"a state id is an integer, got {tr.state!r}", **where)
    if tr.state == previous:
        raise InputError(f"state {tr.state} repeats the previous state", **where)


def _new_labels(counters: dict[str, int], ct: str, n: int) -> list[str]:
    """``n`` fresh labels ``ct-k`` from the type's counter (which continues across demonstrations)."""
    out = []
    for _ in range(n):
        out.append(f"{ct}-{counters.get(ct, 1)}")
        counters[ct] = counters.get(ct, 1) + 1
    return out


def _lose(current: frozenset[str], ct: str, p: int, r: int, counters: dict[str, int], result: Numbered,
          state: int, where: dict) -> frozenset[str]:
    """The labels after a loss of type ``ct`` at step ``r`` of demonstration ``p``: the one label of
    that type goes, or, undecidably, all of them and the rest come back with fresh labels."""
    same = sorted((lab for lab in current if label_type(lab) == ct), key=label_index)
    if not same:
        raise InputError(f"loses a {ct} constraint but state {state} holds none "
                         f"(it holds {sorted(current) or 'nothing'})", **where)
    current = current - set(same)
    if len(same) == 1:
        result.lost[(p, r)] = same[0]
        return current
    new = _new_labels(counters, ct, len(same) - 1)   # undecidable: the remaining ones get fresh labels
    result.renumberings.append(Renumbering(p, r, ct, tuple(same), tuple(new)))
    return current | set(new)


def _check_state(tr: PMTriple, current: frozenset[str], types_of: dict, demo: DemoTriples, i: int,
                 where: dict) -> None:
    """That the state a triple enters holds as many constraints, of the same types, as at its other
    occurrences (``types_of``: state → its types and where they were first seen), and is the free
    state exactly when it holds none."""
    size = len(current)
    types = tuple(sorted(label_type(lab) for lab in current))
    known, at = types_of.setdefault(tr.state, (types, demo.describe(i)))
    if len(known) != size:
        raise InputError(f"state {tr.state} would hold {size} constraints here but {len(known)} at "
                         f"{at}; the triple does not match the state's size", **where)
    if known != types:
        raise InputError(f"state {tr.state} would hold constraints of types {', '.join(types)} here but "
                         f"{', '.join(known)} at {at}; the triple does not match the state's types",
                         **where)
    if (tr.state == demo.free_state) != (size == 0):
        raise InputError(f"state {tr.state} with {size} constraints contradicts the free state "
                         f"{demo.free_state}", **where)


class _UnionFind:
    def __init__(self):
        self.parent: dict[str, str] = {}

    def find(self, a: str) -> str:
        self.parent.setdefault(a, a)
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def union(self, a: str, b: str) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        keep, drop = sorted((ra, rb), key=label_index)
        self.parent[drop] = keep
        return True


@dataclass
class Identification:
    """Labels after merging.

    Attributes
    ----------
    numbered : Numbered
    canonical : dict
        Every numbering label → the label of its merged set (lowest index).
    sequence_merges, extra_merges : list of (str, str)
        Correspondences found from the sequences, and those given from elsewhere.
    """

    numbered: Numbered
    canonical: dict[str, str]
    sequence_merges: list[tuple[str, str]]
    extra_merges: list[tuple[str, str]]

    def sets(self) -> list[list[frozenset[str]]]:
        """``Ω̂`` per demonstration and step, in merged labels."""
        return [[frozenset(self.canonical[lab] for lab in s) for s in sets] for sets in self.numbered.sets]

    def state_sets(self) -> dict[int, list[frozenset[str]]]:
        """State id → the distinct label sets it was given (one, once merging settled it)."""
        out: dict[int, list[frozenset[str]]] = {}
        for sets, states in zip(self.sets(), self.numbered.states, strict=True):
            for s, state in zip(sets, states, strict=True):
                bucket = out.setdefault(state, [])
                if s not in bucket:
                    bucket.append(s)
        return out

    def constraints(self) -> list[str]:
        """The distinct merged labels (``Ω*`` of eq. 3.2)."""
        return sorted(set(self.canonical.values()), key=lambda lab: (label_type(lab), label_index(lab)))

    def co_occurring(self) -> set[frozenset[str]]:
        """Pairs of merged labels that are present together in some state (so distinct)."""
        pairs = set()
        for sets in self.sets():
            for s in sets:
                for a, b in combinations(sorted(s), 2):
                    pairs.add(frozenset((a, b)))
        return pairs


def merge(numbered: Numbered, extra=()) -> Identification:
    """Merging (§3.4.3), plus any ``extra`` label pairs known to correspond."""
    uf = _UnionFind()
    for lab in numbered.labels():
        uf.find(lab)
    extra = [tuple(pair) for pair in extra]
    for a, b in extra:
        uf.union(a, b)
    found: list[tuple[str, str]] = []
    occurrences = {s: occ for s, occ in numbered.occurrences().items() if len(occ) > 1}
    changed = True
    while changed:
        changed = False
        for occ in occurrences.values():
            for (p1, r1), (p2, r2) in combinations(occ, 2):
                A, B = numbered.sets[p1][r1], numbered.sets[p2][r2]
                for t in {label_type(lab) for lab in A | B}:
                    ra = {uf.find(lab): lab for lab in A if label_type(lab) == t}
                    rb = {uf.find(lab): lab for lab in B if label_type(lab) == t}
                    left = set(ra) - set(rb)
                    right = set(rb) - set(ra)
                    if len(left) == 1 and len(right) == 1:
                        a, b = ra[left.pop()], rb[right.pop()]
                        if uf.union(a, b):
                            found.append((a, b))
                            changed = True
    canonical = {lab: uf.find(lab) for lab in numbered.labels()}
    return Identification(numbered, canonical, found, extra)


def identify(demos, extra=()) -> Identification:
    """Generation, numbering and merging in one call."""
    return merge(number(demos), extra)


def demo_triples_from_recording(recording) -> DemoTriples:
    """The PM triples of a :class:`pbd_drake.demonstration.recording.Recording`."""
    path = getattr(recording, "path", None)
    return DemoTriples(
        name=recording.metadata.name,
        triples=tuple(PMTriple(int(s), int(g), str(c)) for s, g, c in
                      zip(recording.triple_states, recording.triple_gl, recording.triple_types, strict=True)),
        free_state=int(recording.metadata.free_state),
        source=None if path is None else str(path),
    )

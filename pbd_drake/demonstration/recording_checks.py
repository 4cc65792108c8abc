"""What makes a recording valid (:mod:`.recording`): physical bounds, array shapes, consistent triples.

:func:`validate` checks a :class:`.recording.Recording` whole, whether read from a file, imported
from CSV or about to be saved; every failure is an :class:`InputError` naming the file and the
field (or, for a CSV import, the line and column).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..inputs import integer
from ..task.contact_type import ContactType

#: Largest ``|t|`` [s].
T_BOUND = 1e10
#: Largest ``|y|, |z|, |θ|, |δ|`` [m, m, rad, m] of ``pose`` and ``true_pose``.
POSE_BOUNDS = (10.0, 10.0, 50.0, 1.0)
#: Largest ``|Fy|, |Fz|, |T|`` [N, N, N m].
WRENCH_BOUNDS = (1e5, 1e5, 1e5)
#: Most triples in one recording.
MAX_TRIPLES = 100_000
#: Largest state id.
STATE_MAX = 2**63 - 1  # the oracle's ids grow combinatorially with the contacts
_COLUMNS = {"pose": ("y", "z", "theta", "delta"), "true_pose": ("y", "z", "theta", "delta"),
            "wrench": ("Fy", "Fz", "T")}
_BOUNDS = {"pose": POSE_BOUNDS, "true_pose": POSE_BOUNDS, "wrench": WRENCH_BOUNDS}


def short_text(value, limit: int = 80) -> str:
    """``value`` as text on one line, at most ``limit`` characters."""
    text = " ".join(str(value).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def fail_field(path, field_name, message):
    raise InputError(message, source=path, field=field_name)


def as_float64(arr):
    """A float array as float64 (a wider float that overflows becomes inf, refused by :func:`validate`)."""
    if arr is None or arr.dtype.kind != "f" or arr.dtype == np.float64:
        return arr
    with np.errstate(over="ignore"):
        return arr.astype(np.float64)


def as_int64(arr, path, name):
    """An integer array as int64; values beyond int64 are refused (no silent wrap-around)."""
    if arr.dtype.kind not in "iu" or arr.dtype == np.int64:
        return arr
    if arr.size and arr.dtype.kind == "u" and int(arr.max()) > np.iinfo(np.int64).max:
        fail_field(path, name, f"value {int(arr.max())} out of range")
    return arr.astype(np.int64)


def _check_floats(path, name, arr, bounds, n):
    width = len(bounds)
    if arr.shape != (n, width) or not np.issubdtype(arr.dtype, np.floating):
        fail_field(path, name, f"expected a float array of shape ({n}, {width}); got {arr.dtype} {arr.shape}")
    if not np.all(np.isfinite(arr)):
        row = int(np.argwhere(~np.isfinite(arr))[0, 0])
        fail_field(path, name, f"non-finite value at sample {row}")
    big = np.abs(arr) > np.asarray(bounds, dtype=float)
    if big.any():
        row, col = (int(i) for i in np.argwhere(big)[0])
        unit = {"theta": "rad", "T": "N m"}.get(_COLUMNS[name][col], "N" if name == "wrench" else "m")
        fail_field(path, name, f"{_COLUMNS[name][col]} = {arr[row, col]:.6g} at sample {row} is physically absurd "
                          f"(|{_COLUMNS[name][col]}| ≤ {bounds[col]:g} {unit})")


def validate(rec, path, lines: tuple[list[int], list[int]] | None = None) -> None:
    """Check a :class:`.recording.Recording` whole; ``lines`` (of a CSV import): the line of each
    sample and of each triple, which the errors then name. In order: the metadata's state ids, the
    times and the streams, the triple arrays, then the triples one by one, then the goal."""
    for key in ("free_state", "goal_state"):
        integer(getattr(rec.metadata, key), source=path, field=f"metadata.{key}", lo=1, hi=STATE_MAX)
    t = rec.t
    if t.ndim != 1 or len(t) < 2 or not np.issubdtype(t.dtype, np.floating):
        fail_field(path, "t", f"expected a float array of shape (N,), N >= 2; got {t.dtype} {t.shape}")
    for name, arr in (("pose", rec.pose), ("wrench", rec.wrench), ("true_pose", rec.true_pose)):
        if arr is not None:
            _check_floats(path, name, arr, _BOUNDS[name], len(t))
    _check_times(t, path, lines)
    m = _check_triple_arrays(rec, path)
    _TripleWalk(rec, path, lines).walk(m)


def _check_times(t: np.ndarray, path, lines) -> None:
    """Finite, within :data:`T_BOUND`, strictly increasing."""
    if not np.all(np.isfinite(t)):
        fail_field(path, "t", f"non-finite time at sample {int(np.argwhere(~np.isfinite(t))[0, 0])}")
    if np.any(np.abs(t) > T_BOUND):
        fail_field(path, "t", f"time {t[np.abs(t) > T_BOUND][0]:.6g} s is out of range (|t| ≤ {T_BOUND:g} s)")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        if lines is not None:
            fail_field(path, f"line {lines[0][k]}, column t", "time is not strictly increasing")
        fail_field(path, "t", f"time is not strictly increasing (at sample {k})")


def _check_triple_arrays(rec, path) -> int:
    """The triples' arrays: one length ``M`` (at most :data:`MAX_TRIPLES`), integers and strings,
    sample indices inside the run and in time order. Returns ``M``."""
    n = len(rec.t)
    m = len(rec.triple_samples) if rec.triple_samples.ndim == 1 else -1
    if m > MAX_TRIPLES:
        fail_field(path, "triple_sample", f"{m} triples; at most {MAX_TRIPLES}")
    for name, arr in (("triple_sample", rec.triple_samples), ("triple_state", rec.triple_states),
                      ("triple_gl", rec.triple_gl)):
        if arr.ndim != 1 or len(arr) != m or not np.issubdtype(arr.dtype, np.integer):
            fail_field(path, name, f"expected an integer array of shape ({max(m, 0)},); got {arr.dtype} {arr.shape}")
    for name, arr in (("triple_type", rec.triple_types), ("truth_contact", rec.truth_contacts)):
        if arr is not None and (arr.ndim != 1 or len(arr) != m or arr.dtype.kind != "U"):
            fail_field(path, name, f"expected a string array of shape ({m},); got {arr.dtype} {arr.shape}")
    if m and (rec.triple_samples.min() < 1 or rec.triple_samples.max() >= n):
        fail_field(path, "triple_sample", f"sample index outside 1..{n - 1}")
    if np.any(np.diff(rec.triple_samples) < 0):
        fail_field(path, "triple_sample", "triples are not in time order")
    return m


class _TripleWalk:
    """The triples in order, each checked against the constraints held so far: ``gl`` ±1, a known
    type, a state id that changes, a loss of a type held, the free state exactly when nothing is
    held, and every visit of a state holding the same types; the last state the goal unless the
    metadata says the run is incomplete."""

    def __init__(self, rec, path, lines):
        self.rec, self.path, self.lines = rec, path, lines
        meta = rec.metadata
        self.count, self.prev = 0, meta.free_state
        self.held: list[str] = []
        self.seen: dict[int, tuple[int, list[str]]] = {meta.free_state: (-1, [])}

    def bad(self, name: str, i: int, message: str):
        if self.lines is not None:
            fail_field(self.path, f"line {self.lines[1][i]}, columns state/gl/ct", message)
        fail_field(self.path, name, f"triple {i} (sample {int(self.rec.triple_samples[i])}): {message}")

    def walk(self, m: int) -> None:
        for i in range(m):
            self.step(i)
        meta = self.rec.metadata
        if not meta.incomplete and self.prev != meta.goal_state:
            lines = self.lines
            field_name = "triple_state" if lines is None or not m else f"line {lines[1][-1]}, columns state/gl/ct"
            fail_field(self.path, field_name, f"the last state is {self.prev}, not the goal {meta.goal_state}; "
                                         "set metadata.incomplete if the demonstration stopped short")

    def step(self, i: int) -> None:
        rec = self.rec
        state, gl, ct = int(rec.triple_states[i]), int(rec.triple_gl[i]), str(rec.triple_types[i])
        if gl not in (-1, 1):
            self.bad("triple_gl", i, f"gl must be +1 or -1, got {gl}")
        if not ContactType.known(ct):
            self.bad("triple_type", i, f"unknown constraint type {short_text(repr(ct))}")
        if not 1 <= state <= STATE_MAX:
            self.bad("triple_state", i, f"state ids are in 1..{STATE_MAX}, got {state}")
        if state == self.prev:
            self.bad("triple_state", i, f"state {state} repeats the previous state; a triple is a change")
        self.count += gl
        if self.count < 0:
            self.bad("triple_gl", i, "loses a constraint in the free state")
        self.hold(i, gl, ct)
        self.check_visit(i, state)
        self.prev = state

    def hold(self, i: int, gl: int, ct: str) -> None:
        """The constraint gained or lost, which must be held."""
        if gl > 0:
            self.held.append(ct)
        elif ct in self.held:
            self.held.remove(ct)
        else:
            self.bad("triple_type", i, f"loses a {ct} constraint but state {self.prev} holds none "
                                       f"(it holds {', '.join(sorted(self.held)) or 'nothing'})")

    def check_visit(self, i: int, state: int) -> None:
        """The state entered holds what it held at its other visits, and is free exactly when empty."""
        free = self.rec.metadata.free_state
        if (state == free) != (self.count == 0):
            self.bad("triple_state", i, f"state {state} with {self.count} constraints is inconsistent "
                                        f"with the free state {free}")
        first, types = self.seen.setdefault(state, (i, sorted(self.held)))
        if len(types) != self.count:
            self.bad("triple_state", i, f"state {state} had {len(types)} constraints before, "
                                        f"{self.count} now; one-constraint changes do not add up")
        if types != sorted(self.held):
            self.bad("triple_type", i, f"state {state} holds constraints of types {', '.join(sorted(self.held))} "
                                       f"here but {', '.join(types)} "
                                       f"{'at the start' if first < 0 else f'at triple {first}'}")

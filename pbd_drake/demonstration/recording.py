"""The recording format: one demonstration per ``.npz`` file, readable with numpy alone.

Format ``pbd_drake.recording``, version 1. ``np.load(path, allow_pickle=False)`` gives:

=================  ===============  ==========================================================
key                shape, dtype     meaning
=================  ===============  ==========================================================
``format``         (), str          ``"pbd_drake.recording"``
``version``        (), int          format version (1)
``metadata``       (), str          JSON: name, strategy, loops, seed, sample_rate_hz,
                                    pose_noise, wrench_noise, pm_debounce, geometry_sha256,
                                    geometry_name, incomplete, free_state, goal_state, source
``t``              (N,), float      sample times [s], strictly increasing
``pose``           (N, 4), float    measured ``[y, z, θ, δ]`` [m, m, rad, m] (the Polhemus)
``wrench``         (N, 3), float    measured ``[Fy, Fz, T]`` [N, N, N m] applied to the spindle,
                                    torque about the body frame's origin (from the JR3s)
``triple_sample``  (M,), int        index of the first sample in the new state
``triple_state``   (M,), int        the PM's new state ``γ``
``triple_gl``      (M,), int        ``+1`` constraint gained, ``-1`` lost
``triple_type``    (M,), str        constraint type ``ct`` (``hev``, ``hve``, ``bev``, ``bve``, …)
``truth_contact``  (M,), str        optional, ground truth: the vertex-edge pair gained or lost
``true_pose``      (N, 4), float    optional, ground truth: the simulated configuration
=================  ===============  ==========================================================

The ``truth_*``/``true_*`` arrays exist only in simulated recordings and serve only to score
what is learned; learning reads ``t``, ``pose``, ``wrench`` and the triples, as the thesis's
system did. The PM reports one constraint change per triple; the first state is the free
state and the last the goal, unless ``metadata.incomplete`` says the run stopped short.

Reading is defensive (:func:`load_recording`, :mod:`.npz_members`): the file is opened as a zip
archive and only the members above are read (any other member is ignored unread). Before a
member is read, its ``.npy`` header is parsed and its shape and dtype checked against what the
member holds: no object dtypes, at most :data:`MAX_MEMBER_BYTES` per member and
:data:`MAX_TOTAL_BYTES` in all, and a deflated member at most :data:`DEFLATE_MAX_RATIO` times its
compressed size. The metadata's fields are typed (:mod:`.recording_metadata`), and values
physically absurd for the spindle task are refused (:mod:`.recording_checks`), with bounds far
beyond any real recording:

=================  ==========================================================
array              bound
=================  ==========================================================
``t``              ``|t| ≤ 1e10 s`` (Unix times in seconds pass)
``pose``           ``|y|, |z| ≤ 10 m``, ``|θ| ≤ 50 rad``, ``|δ| ≤ 1 m``
                   (``true_pose`` alike)
``wrench``         ``|Fy|, |Fz| ≤ 1e5 N``, ``|T| ≤ 1e5 N m``
triples            at most 100 000; state ids in ``1 … 2**63 - 1`` (int64)
=================  ==========================================================

A CSV import (:func:`import_csv`) is at most :data:`CSV_MAX_BYTES` and is checked alike.
"""

from __future__ import annotations

import array as _array
import csv
import io
import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import jsonfile
from ..errors import InputError
from ..inputs import finite_float, integer, read_text
from ..task.contact_type import ContactType
from .npz_members import DEFLATE_MAX_RATIO, MAX_MEMBER_BYTES, MAX_NPY_HEADER, MAX_TOTAL_BYTES, read_members
from .recording_checks import (MAX_TRIPLES, POSE_BOUNDS, STATE_MAX, T_BOUND, WRENCH_BOUNDS, as_float64, as_int64,
                               fail_field, short_text, validate)
from .recording_metadata import RecordingMetadata, read_metadata

__all__ = [
    "CSV_COLUMNS", "CSV_MAX_BYTES", "DEFLATE_MAX_RATIO", "FORMAT", "MAX_MEMBER_BYTES", "MAX_NPY_HEADER",
    "MAX_TOTAL_BYTES", "MAX_TRIPLES", "MEMBERS", "POSE_BOUNDS", "STATE_MAX", "T_BOUND", "VERSION", "WRENCH_BOUNDS",
    "Recording", "RecordingMetadata", "bundled_recordings_dir", "import_csv", "load_recording", "load_recordings",
    "recording_from_arrays",
]

FORMAT = "pbd_drake.recording"
VERSION = 1

#: The members a recording may have; any other member of the archive is never read.
MEMBERS = ("format", "version", "metadata", "t", "pose", "wrench", "triple_sample", "triple_state", "triple_gl",
           "triple_type", "truth_contact", "true_pose")
#: Largest CSV file imported [bytes] (over a million samples).
CSV_MAX_BYTES = 128 * 1024 * 1024


@dataclass
class Recording:
    """One demonstration: sensor streams and the PM's triples.

    Attributes
    ----------
    metadata : RecordingMetadata
    t : ndarray, shape (N,) [s]
    pose : ndarray, shape (N, 4) [m, m, rad, m]
    wrench : ndarray, shape (N, 3) [N, N, N m]
    triple_samples, triple_states, triple_gl : ndarray of int, shape (M,)
    triple_types : ndarray of str, shape (M,)
    truth_contacts : ndarray of str, shape (M,), or None
    true_pose : ndarray, shape (N, 4), or None
    path : Path or None
        The file it was read from (set by :func:`load_recording` and :func:`import_csv`), so that
        errors found later name the file; not saved, not compared.
    """

    metadata: RecordingMetadata
    t: np.ndarray
    pose: np.ndarray
    wrench: np.ndarray
    triple_samples: np.ndarray
    triple_states: np.ndarray
    triple_gl: np.ndarray
    triple_types: np.ndarray
    truth_contacts: np.ndarray | None = None
    true_pose: np.ndarray | None = None
    path: Path | None = field(default=None, compare=False, repr=False)

    @classmethod
    def from_triples(cls, metadata: RecordingMetadata, t, pose, wrench, triples, true_pose=None) -> Recording:
        """Build from :class:`pbd_drake.task.oracle.Triple` objects."""
        return cls(
            metadata=metadata, t=np.asarray(t, float), pose=np.asarray(pose, float),
            wrench=np.asarray(wrench, float),
            triple_samples=np.array([tr.sample for tr in triples], dtype=np.int64),
            triple_states=np.array([tr.state for tr in triples], dtype=np.int64),
            triple_gl=np.array([tr.gl for tr in triples], dtype=np.int64),
            triple_types=np.array([tr.ct for tr in triples], dtype=str).reshape(-1),
            truth_contacts=np.array([tr.contact for tr in triples], dtype=str).reshape(-1),
            true_pose=None if true_pose is None else np.asarray(true_pose, float),
        )

    # ----- derived views --------------------------------------------------------------
    def state_sequence(self) -> list[int]:
        """Visited states in order, starting with the free state."""
        return [int(self.metadata.free_state)] + [int(s) for s in self.triple_states]

    def sample_states(self) -> np.ndarray:
        """The PM state at every sample, shape ``(N,)`` (the last triple of a sample wins)."""
        states = np.full(len(self.t), self.metadata.free_state, dtype=np.int64)
        for sample, state in zip(self.triple_samples, self.triple_states, strict=True):
            states[sample:] = state
        return states

    # ----- files ----------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        out = {
            "format": np.array(FORMAT), "version": np.array(VERSION),
            "metadata": np.array(json.dumps(asdict(self.metadata), sort_keys=True)),
            "t": self.t, "pose": self.pose, "wrench": self.wrench,
            "triple_sample": self.triple_samples, "triple_state": self.triple_states,
            "triple_gl": self.triple_gl, "triple_type": self.triple_types.astype(str),
        }
        if self.truth_contacts is not None:
            out["truth_contact"] = self.truth_contacts.astype(str)
        if self.true_pose is not None:
            out["true_pose"] = self.true_pose
        return out

    def save(self, path: str | Path) -> Path:
        """Write atomically (a unique temporary file renamed into place, removed on failure).

        Validates first, so an invalid recording is never written.
        """
        path = Path(path)
        validate(self, path)
        arrays = self.arrays()
        return jsonfile.write_with(path, lambda fh: np.savez_compressed(fh, **arrays))

    def npz_bytes(self) -> bytes:
        """The ``.npz`` file's bytes (validated first), for writing several files all or nothing."""
        validate(self, f"({self.metadata.name})")
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **self.arrays())
        return buffer.getvalue()


def load_recording(path: str | Path) -> Recording:
    """Read and validate a recording. Raises :class:`InputError` naming the file and the field.

    Only the known members are read, each after its header was checked (module docstring).
    """
    path = Path(path)
    rec = recording_from_arrays(read_members(path, MEMBERS), path)
    rec.path = path
    return rec


def recording_from_arrays(arrays: dict[str, np.ndarray], path) -> Recording:
    """Validate the arrays of a recording file and build the :class:`Recording`."""
    for key in ("format", "version", "metadata", "t", "pose", "wrench", "triple_sample", "triple_state",
                "triple_gl", "triple_type"):
        if key not in arrays:
            fail_field(path, key, "missing array")
    fmt = arrays["format"]
    if fmt.shape != () or fmt.dtype.kind != "U" or str(fmt[()]) != FORMAT:
        fail_field(path, "format", f"expected {FORMAT!r}, got {short_text(repr(fmt))}")
    raw_version = arrays["version"]
    if raw_version.shape != () or raw_version.dtype.kind not in "iuf":
        fail_field(path, "version", f"expected an integer, got {short_text(repr(raw_version))}")
    version = integer(raw_version[()], source=path, field="version")
    if version > VERSION:
        fail_field(path, "version",
              f"version {version} is newer than this pbd_drake reads ({VERSION}); upgrade pbd_drake")
    if version < 1:
        fail_field(path, "version", f"unknown version {version}")
    meta = read_metadata(arrays["metadata"], path)
    rec = Recording(
        metadata=meta, t=as_float64(arrays["t"]), pose=as_float64(arrays["pose"]), wrench=as_float64(arrays["wrench"]),
        triple_samples=as_int64(arrays["triple_sample"], path, "triple_sample"),
        triple_states=as_int64(arrays["triple_state"], path, "triple_state"),
        triple_gl=as_int64(arrays["triple_gl"], path, "triple_gl"), triple_types=arrays["triple_type"],
        truth_contacts=arrays.get("truth_contact"), true_pose=as_float64(arrays.get("true_pose")),
    )
    validate(rec, path)
    return rec


# ---------------------------------------------------------------------------------------
# CSV import
# ---------------------------------------------------------------------------------------

CSV_COLUMNS = ("t", "y", "z", "theta", "delta", "Fy", "Fz", "T", "state", "gl", "ct")


def import_csv(path: str | Path, *, name: str | None = None, strategy=(), incomplete: bool = False,
               free_state: int = 2, goal_state: int = 1) -> Recording:
    """Read a user's own recording from CSV (header required, comma-separated, UTF-8).

    Columns ``t, y, z, theta, delta, Fy, Fz, T`` (SI units, as the ``.npz`` format) and the
    PM columns ``state, gl, ct``, empty except on the sample where the PM reported a new
    state. A second change reported at the same sample goes on an extra row whose eight
    data fields are empty. Other columns are ignored; a row with fewer or more fields than
    the header is refused. A leading byte-order mark (as spreadsheets write it) is dropped.
    Raises :class:`InputError` naming the file, line and column.
    """
    path = Path(path)
    text = read_text(path, max_bytes=CSV_MAX_BYTES)
    reader = csv.reader(_lines(text))
    values = _array.array("d")
    sample_lines: list[int] = []
    triples, triple_lines = [], []
    try:
        header = [h.strip() for h in next(reader, [])]
        for c in CSV_COLUMNS:
            if header.count(c) > 1:
                fail_field(path, "header", f"column {c} appears {header.count(c)} times")
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            fail_field(path, "header", f"missing column(s) {', '.join(missing)} (expected {', '.join(CSV_COLUMNS)})")
        col = {c: header.index(c) for c in CSV_COLUMNS}
        for row in reader:
            line = reader.line_num
            if not row:
                continue  # a blank line
            if len(row) < len(header):
                fail_field(path, f"line {line}, column {header[len(row)] or len(row) + 1}",
                      f"missing field (the row has {len(row)} fields, the header {len(header)})")
            if len(row) > len(header):
                fail_field(path, f"line {line}, column {len(header) + 1}",
                      f"extra field {short_text(repr(row[len(header)]), 40)} beyond the header's {len(header)} columns")
            cells = [row[col[c]].strip() for c in CSV_COLUMNS]
            if any(cells[:8]):
                values.extend(_csv_number(v, c, path, line) for c, v in zip(CSV_COLUMNS[:8], cells[:8], strict=True))
                sample_lines.append(line)
            elif any(cells[8:]) and not sample_lines:
                fail_field(path, f"line {line}", "an event row with no sample before it")
            if any(cells[8:]):
                triples.append(_csv_triple(cells[8:], path, line, len(sample_lines) - 1))
                triple_lines.append(line)
    except csv.Error as exc:
        raise InputError(f"not valid CSV ({exc})", source=path, field=f"line {reader.line_num}") from None
    if len(sample_lines) < 2:
        fail_field(path, "rows", "need at least two samples")
    data = np.frombuffer(values, dtype=float).reshape(-1, 8)
    with np.errstate(divide="ignore", over="ignore"):
        rate = float(1.0 / np.median(np.diff(data[:, 0])))
    meta = RecordingMetadata(name=name or path.stem, strategy=list(strategy), incomplete=incomplete,
                             free_state=free_state, goal_state=goal_state, source=f"imported from {path.name}",
                             sample_rate_hz=rate if math.isfinite(rate) and rate > 0 else None)
    rec = Recording(
        metadata=meta, t=data[:, 0].copy(), pose=data[:, 1:5].copy(), wrench=data[:, 5:8].copy(),
        triple_samples=np.array([s for s, *_ in triples], dtype=np.int64),
        triple_states=np.array([s for _, s, _, _ in triples], dtype=np.int64),
        triple_gl=np.array([g for *_, g, _ in triples], dtype=np.int64),
        triple_types=np.array([c for *_, c in triples], dtype=str).reshape(-1),
        path=path,
    )
    validate(rec, path, lines=(sample_lines, triple_lines))
    return rec


_LINE = re.compile(r"[^\r\n]*(?:\r\n|\r|\n)|[^\r\n]+")


def _lines(text: str):
    """The lines of ``text`` with their ends (``\\n``, ``\\r\\n`` or ``\\r``), one at a time (no copy)."""
    return (m.group() for m in _LINE.finditer(text))


#: Range of each CSV data column, ``|value| ≤ bound`` (module docstring).
_CSV_BOUNDS = dict(zip(CSV_COLUMNS[:8], (T_BOUND, *POSE_BOUNDS, *WRENCH_BOUNDS), strict=True))


def _csv_number(cell: str, column: str, path, line: int) -> float:
    where = f"line {line}, column {column}"
    try:
        value = float(cell)
    except ValueError:
        fail_field(path, where, f"expected a number, got {short_text(repr(cell), 40)}")
    bound = _CSV_BOUNDS[column]
    return finite_float(value, source=path, field=where, lo=-bound, hi=bound)


def _csv_triple(cells: list[str], path, line: int, sample: int) -> tuple[int, int, int, str]:
    if not all(cells):
        fail_field(path, f"line {line}, columns state/gl/ct", "fill all three or none")
    try:
        state, gl = int(cells[0]), int(cells[1])
    except ValueError:
        fail_field(path, f"line {line}, columns state/gl",
              f"expected integers, got {short_text(repr(cells[0]), 30)}, {short_text(repr(cells[1]), 30)}")
    integer(state, source=path, field=f"line {line}, column state", lo=1, hi=STATE_MAX)
    if gl not in (-1, 1):
        fail_field(path, f"line {line}, column gl", f"gl must be +1 or -1, got {gl}")
    if not ContactType.known(cells[2]):
        fail_field(path, f"line {line}, column ct", f"unknown constraint type {short_text(repr(cells[2]), 30)} "
                                               f"(expected one of {', '.join(t.value for t in ContactType)})")
    return sample, state, gl, cells[2]


def bundled_recordings_dir() -> Path:
    """The bundled six demonstrations (``pbd_drake/data/demonstrations``)."""
    from importlib import resources

    return Path(str(resources.files("pbd_drake") / "data" / "demonstrations"))


def load_recordings(folder: str | Path | None = None) -> list[Recording]:
    """Every ``*.npz`` recording in ``folder`` (default: the bundled set), in name order."""
    folder = Path(folder) if folder is not None else bundled_recordings_dir()
    if not folder.is_dir():
        raise InputError("not a folder of recordings", source=folder)
    files = sorted(folder.glob("*.npz"))
    if not files:
        raise InputError("no .npz recordings in this folder", source=folder)
    return [load_recording(f) for f in files]

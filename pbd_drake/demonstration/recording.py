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
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from ..errors import InputError

FORMAT = "pbd_drake.recording"
VERSION = 1
CONSTRAINT_TYPES = ("hev", "hve", "bev", "bve", "hev_right", "hve_right", "bev_left", "bve_left")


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


_META_TYPES = {
    "name": (str,), "strategy": (list,), "loops": (list,), "seed": (int, type(None)),
    "sample_rate_hz": (int, float, type(None)), "pose_noise": (list, type(None)),
    "wrench_noise": (list, type(None)), "pm_debounce": (int, type(None)),
    "geometry_sha256": (str, type(None)), "geometry_name": (str, type(None)), "incomplete": (bool,),
    "free_state": (int,), "goal_state": (int,), "source": (str,),
}
_REQUIRED_META = ("name", "incomplete", "free_state", "goal_state")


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

    @classmethod
    def from_triples(cls, metadata: RecordingMetadata, t, pose, wrench, triples, true_pose=None) -> "Recording":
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
        for sample, state in zip(self.triple_samples, self.triple_states):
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
        """Write atomically (a temporary file renamed into place). Validates first."""
        path = Path(path)
        _validate(self, path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **self.arrays())
        tmp.replace(path)
        return path


def load_recording(path: str | Path) -> Recording:
    """Read and validate a recording. Raises :class:`InputError` naming the file and the field."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise InputError("no such recording", source=path) from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"not a readable .npz recording ({exc.__class__.__name__}: {exc})", source=path) from None
    return recording_from_arrays(arrays, path)


def _fail(path, field_name, message):
    raise InputError(message, source=path, field=field_name)


def recording_from_arrays(arrays: dict[str, np.ndarray], path) -> Recording:
    """Validate the arrays of a recording file and build the :class:`Recording`."""
    for key in ("format", "version", "metadata", "t", "pose", "wrench", "triple_sample", "triple_state",
                "triple_gl", "triple_type"):
        if key not in arrays:
            _fail(path, key, "missing array")
    if arrays["format"].shape != () or str(arrays["format"]) != FORMAT:
        _fail(path, "format", f"expected {FORMAT!r}, got {arrays['format']!r}")
    try:
        version = int(arrays["version"])
    except (TypeError, ValueError):
        _fail(path, "version", f"expected an integer, got {arrays['version']!r}")
    if version > VERSION:
        _fail(path, "version", f"version {version} is newer than this pbd_drake reads ({VERSION}); upgrade pbd_drake")
    if version < 1:
        _fail(path, "version", f"unknown version {version}")
    try:
        raw_meta = json.loads(str(arrays["metadata"]))
    except json.JSONDecodeError as exc:
        _fail(path, "metadata", f"not valid JSON ({exc.msg})")
    if not isinstance(raw_meta, dict):
        _fail(path, "metadata", "expected a JSON object")
    for key in _REQUIRED_META:
        if key not in raw_meta:
            _fail(path, f"metadata.{key}", "missing field")
    known = {f.name for f in fields(RecordingMetadata)}
    for key, value in raw_meta.items():
        if key not in known:
            _fail(path, f"metadata.{key}", "unknown field")
        types = _META_TYPES[key]
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            _fail(path, f"metadata.{key}", f"wrong type {type(value).__name__}")
    meta = RecordingMetadata(**raw_meta)
    rec = Recording(
        metadata=meta, t=arrays["t"], pose=arrays["pose"], wrench=arrays["wrench"],
        triple_samples=arrays["triple_sample"], triple_states=arrays["triple_state"],
        triple_gl=arrays["triple_gl"], triple_types=arrays["triple_type"],
        truth_contacts=arrays.get("truth_contact"), true_pose=arrays.get("true_pose"),
    )
    _validate(rec, path)
    return rec


def _validate(rec: Recording, path) -> None:
    t, pose, wrench = rec.t, rec.pose, rec.wrench
    if t.ndim != 1 or len(t) < 2 or not np.issubdtype(t.dtype, np.floating):
        _fail(path, "t", f"expected a float array of shape (N,), N >= 2; got {t.dtype} {t.shape}")
    n = len(t)
    for name, arr, width in (("pose", pose, 4), ("wrench", wrench, 3), ("true_pose", rec.true_pose, 4)):
        if arr is None:
            continue
        if arr.shape != (n, width) or not np.issubdtype(arr.dtype, np.floating):
            _fail(path, name, f"expected a float array of shape ({n}, {width}); got {arr.dtype} {arr.shape}")
        if not np.all(np.isfinite(arr)):
            row = int(np.argwhere(~np.isfinite(arr))[0, 0])
            _fail(path, name, f"non-finite value at sample {row}")
    if not np.all(np.isfinite(t)):
        _fail(path, "t", "non-finite time")
    if np.any(np.diff(t) <= 0):
        _fail(path, "t", f"time is not strictly increasing (at sample {int(np.argmax(np.diff(t) <= 0)) + 1})")
    m = len(rec.triple_samples)
    for name, arr in (("triple_sample", rec.triple_samples), ("triple_state", rec.triple_states),
                      ("triple_gl", rec.triple_gl)):
        if arr.ndim != 1 or len(arr) != m or not np.issubdtype(arr.dtype, np.integer):
            _fail(path, name, f"expected an integer array of shape ({m},); got {arr.dtype} {arr.shape}")
    for name, arr in (("triple_type", rec.triple_types), ("truth_contact", rec.truth_contacts)):
        if arr is not None and (arr.ndim != 1 or len(arr) != m or arr.dtype.kind != "U"):
            _fail(path, name, f"expected a string array of shape ({m},); got {arr.dtype} {arr.shape}")
    if m and (rec.triple_samples.min() < 1 or rec.triple_samples.max() >= n):
        _fail(path, "triple_sample", f"sample index outside 1..{n - 1}")
    if np.any(np.diff(rec.triple_samples) < 0):
        _fail(path, "triple_sample", "triples are not in time order")
    meta = rec.metadata
    count, prev = 0, meta.free_state
    seen_count: dict[int, int] = {meta.free_state: 0}
    for i in range(m):
        state, gl, ct = int(rec.triple_states[i]), int(rec.triple_gl[i]), str(rec.triple_types[i])
        where = f"triple {i} (sample {int(rec.triple_samples[i])})"
        if gl not in (-1, 1):
            _fail(path, "triple_gl", f"{where}: gl must be +1 or -1, got {gl}")
        if ct not in CONSTRAINT_TYPES:
            _fail(path, "triple_type", f"{where}: unknown constraint type {ct!r}")
        if state < 1:
            _fail(path, "triple_state", f"{where}: state ids are positive, got {state}")
        if state == prev:
            _fail(path, "triple_state", f"{where}: state {state} repeats the previous state; a triple is a change")
        count += gl
        if count < 0:
            _fail(path, "triple_gl", f"{where}: loses a constraint in the free state")
        if (state == meta.free_state) != (count == 0):
            _fail(path, "triple_state", f"{where}: state {state} with {count} constraints is inconsistent "
                                        f"with the free state {meta.free_state}")
        if seen_count.setdefault(state, count) != count:
            _fail(path, "triple_state", f"{where}: state {state} had {seen_count[state]} constraints before, "
                                        f"{count} now; one-constraint changes do not add up")
        prev = state
    last = prev
    if not meta.incomplete and last != meta.goal_state:
        _fail(path, "triple_state", f"the last state is {last}, not the goal {meta.goal_state}; "
                                    "set metadata.incomplete if the demonstration stopped short")


# ---------------------------------------------------------------------------------------
# CSV import
# ---------------------------------------------------------------------------------------

CSV_COLUMNS = ("t", "y", "z", "theta", "delta", "Fy", "Fz", "T", "state", "gl", "ct")


def import_csv(path: str | Path, *, name: str | None = None, strategy=(), incomplete: bool = False,
               free_state: int = 2, goal_state: int = 1) -> Recording:
    """Read a user's own recording from CSV (header required, comma-separated).

    Columns ``t, y, z, theta, delta, Fy, Fz, T`` (SI units, as the ``.npz`` format) and the
    PM columns ``state, gl, ct``, empty except on the sample where the PM reported a new
    state. A second change reported at the same sample goes on an extra row whose eight
    data fields are empty. Raises :class:`InputError` naming the file, line and column.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", source=path) from None
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        _fail(path, "header", f"missing column(s) {', '.join(missing)} (expected {', '.join(CSV_COLUMNS)})")
    reader.fieldnames = header
    rows, triples = [], []
    for line_no, row in enumerate(reader, start=2):
        values = [(row.get(c) or "").strip() for c in CSV_COLUMNS[:8]]
        if any(values):
            try:
                numbers = [float(v) for v in values]
            except ValueError:
                bad = next(c for c, v in zip(CSV_COLUMNS, values) if not _is_float(v))
                _fail(path, f"line {line_no}, column {bad}", f"expected a number, got {row.get(bad)!r}")
            rows.append(numbers)
        elif not rows:
            _fail(path, f"line {line_no}", "an event row with no sample before it")
        pm = [(row.get(c) or "").strip() for c in ("state", "gl", "ct")]
        if any(pm):
            if not all(pm):
                _fail(path, f"line {line_no}, columns state/gl/ct", "fill all three or none")
            try:
                state, gl = int(pm[0]), int(pm[1])
            except ValueError:
                _fail(path, f"line {line_no}, columns state/gl", f"expected integers, got {pm[0]!r}, {pm[1]!r}")
            triples.append((len(rows) - 1, state, gl, pm[2]))
    if len(rows) < 2:
        _fail(path, "rows", "need at least two samples")
    data = np.array(rows, dtype=float)
    meta = RecordingMetadata(name=name or path.stem, strategy=list(strategy), incomplete=incomplete,
                             free_state=free_state, goal_state=goal_state, source=f"imported from {path.name}",
                             sample_rate_hz=float(1.0 / np.median(np.diff(data[:, 0]))) if len(data) > 1 else None)
    rec = Recording(
        metadata=meta, t=data[:, 0].copy(), pose=data[:, 1:5].copy(), wrench=data[:, 5:8].copy(),
        triple_samples=np.array([s for s, *_ in triples], dtype=np.int64),
        triple_states=np.array([s for _, s, _, _ in triples], dtype=np.int64),
        triple_gl=np.array([g for *_, g, _ in triples], dtype=np.int64),
        triple_types=np.array([c for *_, c in triples], dtype=str).reshape(-1),
    )
    _validate(rec, path)
    return rec


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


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

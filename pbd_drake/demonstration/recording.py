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

Reading is defensive (:func:`load_recording`): the file is opened as a zip archive and only
the members above are read (any other member is ignored unread). Before a member is read,
its ``.npy`` header is parsed and its shape and dtype checked against what the member holds:
no object dtypes, at most :data:`MAX_MEMBER_BYTES` per member and :data:`MAX_TOTAL_BYTES` in
all, and a deflated member at most :data:`DEFLATE_MAX_RATIO` times its compressed size.
Values physically absurd for the spindle task are refused, with bounds far beyond any real
recording (the bundled ones stay below 0.08 m, 0.33 rad, 0.04 m and 21 N):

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
import os
import re
import struct
import zipfile
import zlib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from .. import jsonfile
from ..errors import InputError
from ..inputs import finite_float, integer, read_text
from ..task.contact_type import ContactType

FORMAT = "pbd_drake.recording"
VERSION = 1

#: The members a recording may have; any other member of the archive is never read.
MEMBERS = ("format", "version", "metadata", "t", "pose", "wrench", "triple_sample", "triple_state", "triple_gl",
           "triple_type", "truth_contact", "true_pose")
#: Largest uncompressed member [bytes] (8 million samples of ``pose``).
MAX_MEMBER_BYTES = 256 * 1024 * 1024
#: Largest uncompressed sum of the members read [bytes].
MAX_TOTAL_BYTES = 512 * 1024 * 1024
#: Deflate cannot compress better than about 1032:1, so a member claiming more is damaged.
DEFLATE_MAX_RATIO = 1032
#: Longest ``.npy`` header read (numpy's own limit).
MAX_NPY_HEADER = 10_000
#: Largest CSV file imported [bytes] (over a million samples).
CSV_MAX_BYTES = 128 * 1024 * 1024
#: Largest ``|t|`` [s].
T_BOUND = 1e10
#: Largest ``|y|, |z|, |θ|, |δ|`` [m, m, rad, m] of ``pose`` and ``true_pose``.
POSE_BOUNDS = (10.0, 10.0, 50.0, 1.0)
#: Largest ``|Fy|, |Fz|, |T|`` [N, N, N m].
WRENCH_BOUNDS = (1e5, 1e5, 1e5)
#: Most triples in one recording.
MAX_TRIPLES = 100_000
#: Largest state id.
STATE_MAX = 2**63 - 1  # the oracle's ids grow combinatorially with the contacts (seed 1 reaches 3 841 799 075)
_COLUMNS = {"pose": ("y", "z", "theta", "delta"), "true_pose": ("y", "z", "theta", "delta"),
            "wrench": ("Fy", "Fz", "T")}
_BOUNDS = {"pose": POSE_BOUNDS, "true_pose": POSE_BOUNDS, "wrench": WRENCH_BOUNDS}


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
        _validate(self, path)
        arrays = self.arrays()
        return jsonfile.write_with(path, lambda fh: np.savez_compressed(fh, **arrays))

    def npz_bytes(self) -> bytes:
        """The ``.npz`` file's bytes (validated first), for writing several files all or nothing."""
        _validate(self, f"({self.metadata.name})")
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **self.arrays())
        return buffer.getvalue()


def load_recording(path: str | Path) -> Recording:
    """Read and validate a recording. Raises :class:`InputError` naming the file and the field.

    Only the known members are read, each after its header was checked (module docstring).
    """
    path = Path(path)
    rec = recording_from_arrays(_read_members(path), path)
    rec.path = path
    return rec


def _read_members(path: Path) -> dict[str, np.ndarray]:
    """The known members of the ``.npz`` at ``path``, each checked before it is read.

    The archive is read from the file as needed: other members, however large, cost nothing.
    """
    try:
        fh = open(path, "rb")  # noqa: SIM115 - closed below, after the archive
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror or exc})", source=path) from None
    with fh:
        try:
            file_bytes = os.fstat(fh.fileno()).st_size
            head = fh.read(4)
            fh.seek(0)
            archive = zipfile.ZipFile(fh)
        except zipfile.BadZipFile:
            what = "a truncated or damaged zip archive" if head == b"PK\x03\x04" else "not a zip archive"
            raise InputError(f"not a readable .npz recording ({what})", source=path) from None
        except (OSError, EOFError, ValueError, struct.error, NotImplementedError) as exc:
            raise InputError(f"not a readable .npz recording (damaged zip archive: {_short(exc)})",
                             source=path) from None
        arrays, total = {}, 0
        with archive:
            for key in MEMBERS:
                info = archive.NameToInfo.get(f"{key}.npy")
                if info is None:
                    continue  # a missing member is named by recording_from_arrays
                total += _check_member_info(info, file_bytes, path, key)
                if total > MAX_TOTAL_BYTES:
                    raise InputError(f"the members add up to more than {MAX_TOTAL_BYTES} bytes uncompressed",
                                     source=path, field=key)
                try:
                    with archive.open(info) as member:
                        arrays[key] = _read_npy(member, info.file_size, path, key)
                except InputError:
                    raise
                except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, struct.error,
                        NotImplementedError, RuntimeError) as exc:
                    raise InputError(f"cannot read this member ({_short(exc)})", source=path, field=key) from None
    return arrays


def _check_member_info(info: zipfile.ZipInfo, file_bytes: int, path, key) -> int:
    """A member's declared sizes, against the archive's size and the caps; its uncompressed size."""
    if info.flag_bits & 0x1:
        raise InputError("the member is encrypted", source=path, field=key)
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise InputError(f"unsupported compression (method {info.compress_type}; .npz uses stored or deflate)",
                         source=path, field=key)
    if info.compress_size > file_bytes:
        raise InputError(f"the member claims {info.compress_size} bytes, more than the whole file "
                         f"({file_bytes} bytes)", source=path, field=key)
    limit = MAX_MEMBER_BYTES
    if info.compress_type == zipfile.ZIP_STORED:
        limit = min(limit, info.compress_size)
    else:
        limit = min(limit, DEFLATE_MAX_RATIO * info.compress_size + 1024)
    if info.file_size > limit:
        raise InputError(f"the member claims {info.file_size} bytes uncompressed, more than it can hold "
                         f"(at most {limit})", source=path, field=key)
    return info.file_size


def _read_exactly(fh, n: int, what: str) -> bytes:
    data = fh.read(n)
    if len(data) != n:
        raise ValueError(f"ends inside the {what}")
    return data


def _read_npy(fh, member_bytes: int, path, key) -> np.ndarray:
    """One ``.npy`` member: the header parsed and checked, then exactly the data it announces."""
    fmt = np.lib.format
    major, minor = fmt.read_magic(fh)
    if (major, minor) not in ((1, 0), (2, 0)):
        raise InputError(f"not a .npy array this reads (format version {major}.{minor})", source=path, field=key)
    size_fmt = "<H" if major == 1 else "<I"
    raw_len = _read_exactly(fh, struct.calcsize(size_fmt), ".npy header")
    header_len = struct.unpack(size_fmt, raw_len)[0]
    if header_len > MAX_NPY_HEADER:
        raise InputError(f"the .npy header is {header_len} bytes long (at most {MAX_NPY_HEADER})",
                         source=path, field=key)
    header = io.BytesIO(raw_len + _read_exactly(fh, header_len, ".npy header"))
    try:
        reader = fmt.read_array_header_1_0 if major == 1 else fmt.read_array_header_2_0
        shape, fortran, dtype = reader(header, max_header_size=MAX_NPY_HEADER)
    except (ValueError, TypeError, SyntaxError, RecursionError, KeyError, OverflowError) as exc:
        raise InputError(f"not a valid .npy header ({_short(exc)})", source=path, field=key) from None
    if dtype.hasobject or dtype.kind not in "biufSU" or dtype.fields is not None or dtype.subdtype is not None:
        raise InputError(f"unsupported dtype {dtype} (numbers and strings only; never objects)",
                         source=path, field=key)
    if dtype.itemsize == 0 or any(n < 0 for n in shape):
        raise InputError(f"invalid header: shape {shape}, dtype {dtype}", source=path, field=key)
    count = math.prod(shape)
    nbytes = count * dtype.itemsize
    available = member_bytes - len(fmt.MAGIC_PREFIX) - 2 - len(raw_len) - header_len
    if nbytes != available:
        raise InputError(f"the header announces shape {shape} {dtype} ({nbytes} bytes) but the member holds "
                         f"{max(available, 0)} bytes of data", source=path, field=key)
    data = bytearray(_read_exactly(fh, nbytes, "array data"))
    if fh.read(1):  # also reaches the end of the member, where zipfile checks the CRC
        raise ValueError("data beyond the announced array")
    a = np.frombuffer(data, dtype=dtype, count=count)
    return a.reshape(shape[::-1]).T if fortran else a.reshape(shape)


def _short(value, limit: int = 80) -> str:
    """``value`` as text on one line, at most ``limit`` characters."""
    text = " ".join(str(value).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _fail(path, field_name, message):
    raise InputError(message, source=path, field=field_name)


def recording_from_arrays(arrays: dict[str, np.ndarray], path) -> Recording:
    """Validate the arrays of a recording file and build the :class:`Recording`."""
    for key in ("format", "version", "metadata", "t", "pose", "wrench", "triple_sample", "triple_state",
                "triple_gl", "triple_type"):
        if key not in arrays:
            _fail(path, key, "missing array")
    fmt = arrays["format"]
    if fmt.shape != () or fmt.dtype.kind != "U" or str(fmt[()]) != FORMAT:
        _fail(path, "format", f"expected {FORMAT!r}, got {_short(repr(fmt))}")
    raw_version = arrays["version"]
    if raw_version.shape != () or raw_version.dtype.kind not in "iuf":
        _fail(path, "version", f"expected an integer, got {_short(repr(raw_version))}")
    version = integer(raw_version[()], source=path, field="version")
    if version > VERSION:
        _fail(path, "version", f"version {version} is newer than this pbd_drake reads ({VERSION}); upgrade pbd_drake")
    if version < 1:
        _fail(path, "version", f"unknown version {version}")
    meta = _metadata(arrays["metadata"], path)
    rec = Recording(
        metadata=meta, t=_floats(arrays["t"]), pose=_floats(arrays["pose"]), wrench=_floats(arrays["wrench"]),
        triple_samples=_ints(arrays["triple_sample"], path, "triple_sample"),
        triple_states=_ints(arrays["triple_state"], path, "triple_state"),
        triple_gl=_ints(arrays["triple_gl"], path, "triple_gl"), triple_types=arrays["triple_type"],
        truth_contacts=arrays.get("truth_contact"), true_pose=_floats(arrays.get("true_pose")),
    )
    _validate(rec, path)
    return rec


def _metadata(raw: np.ndarray, path) -> RecordingMetadata:
    """The ``metadata`` member: strict JSON (:func:`pbd_drake.jsonfile.parse_json`), every field typed."""
    if raw.shape != () or raw.dtype.kind != "U":
        _fail(path, "metadata", f"expected a JSON string, got a {raw.dtype} array of shape {raw.shape}")
    try:
        raw_meta = jsonfile.parse_json(str(raw[()]), path)
    except InputError as exc:
        raise InputError(exc.message, source=path, field="metadata") from None
    if not isinstance(raw_meta, dict):
        _fail(path, "metadata", "expected a JSON object")
    for key in _REQUIRED_META:
        if key not in raw_meta:
            _fail(path, f"metadata.{key}", "missing field")
    known = {f.name for f in fields(RecordingMetadata)}
    for key, value in raw_meta.items():
        where = f"metadata.{_short(key, 40)}"
        if key not in known:
            _fail(path, where, "unknown field")
        types = _META_TYPES[key]
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            _fail(path, where, f"wrong type {type(value).__name__}")
        if key in ("strategy", "loops"):
            for i, item in enumerate(value):
                if not isinstance(item, str):
                    _fail(path, f"{where}[{i}]", f"expected a string, got {type(item).__name__}")
        elif key in ("pose_noise", "wrench_noise") and value is not None:
            width = 4 if key == "pose_noise" else 3
            if len(value) != width:
                _fail(path, where, f"expected {width} numbers, got {len(value)}")
            for i, item in enumerate(value):
                finite_float(item, source=path, field=f"{where}[{i}]", lo=0.0)
        elif key == "sample_rate_hz" and value is not None:
            finite_float(value, source=path, field=where, lo=0.0, lo_open=True)
        elif key == "pm_debounce" and value is not None:
            integer(value, source=path, field=where, lo=0)
    return RecordingMetadata(**raw_meta)


def _floats(arr):
    """A float array as float64 (a wider float that overflows becomes inf, refused by :func:`_validate`)."""
    if arr is None or arr.dtype.kind != "f" or arr.dtype == np.float64:
        return arr
    with np.errstate(over="ignore"):
        return arr.astype(np.float64)


def _ints(arr, path, name):
    """An integer array as int64; values beyond int64 are refused (no silent wrap-around)."""
    if arr.dtype.kind not in "iu" or arr.dtype == np.int64:
        return arr
    if arr.size and arr.dtype.kind == "u" and int(arr.max()) > np.iinfo(np.int64).max:
        _fail(path, name, f"value {int(arr.max())} out of range")
    return arr.astype(np.int64)


def _check_floats(path, name, arr, bounds, n):
    width = len(bounds)
    if arr.shape != (n, width) or not np.issubdtype(arr.dtype, np.floating):
        _fail(path, name, f"expected a float array of shape ({n}, {width}); got {arr.dtype} {arr.shape}")
    if not np.all(np.isfinite(arr)):
        row = int(np.argwhere(~np.isfinite(arr))[0, 0])
        _fail(path, name, f"non-finite value at sample {row}")
    big = np.abs(arr) > np.asarray(bounds, dtype=float)
    if big.any():
        row, col = (int(i) for i in np.argwhere(big)[0])
        unit = {"theta": "rad", "T": "N m"}.get(_COLUMNS[name][col], "N" if name == "wrench" else "m")
        _fail(path, name, f"{_COLUMNS[name][col]} = {arr[row, col]:.6g} at sample {row} is physically absurd "
                          f"(|{_COLUMNS[name][col]}| ≤ {bounds[col]:g} {unit})")


def _validate(rec: Recording, path, lines: tuple[list[int], list[int]] | None = None) -> None:
    """Check ``rec`` whole; ``lines`` (of a CSV import): the line of each sample and of each triple."""
    t, pose, wrench = rec.t, rec.pose, rec.wrench
    meta = rec.metadata
    for key in ("free_state", "goal_state"):
        integer(getattr(meta, key), source=path, field=f"metadata.{key}", lo=1, hi=STATE_MAX)
    if t.ndim != 1 or len(t) < 2 or not np.issubdtype(t.dtype, np.floating):
        _fail(path, "t", f"expected a float array of shape (N,), N >= 2; got {t.dtype} {t.shape}")
    n = len(t)
    for name, arr in (("pose", pose), ("wrench", wrench), ("true_pose", rec.true_pose)):
        if arr is not None:
            _check_floats(path, name, arr, _BOUNDS[name], n)
    if not np.all(np.isfinite(t)):
        _fail(path, "t", f"non-finite time at sample {int(np.argwhere(~np.isfinite(t))[0, 0])}")
    if np.any(np.abs(t) > T_BOUND):
        _fail(path, "t", f"time {t[np.abs(t) > T_BOUND][0]:.6g} s is out of range (|t| ≤ {T_BOUND:g} s)")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        if lines is not None:
            _fail(path, f"line {lines[0][k]}, column t", "time is not strictly increasing")
        _fail(path, "t", f"time is not strictly increasing (at sample {k})")
    m = len(rec.triple_samples) if rec.triple_samples.ndim == 1 else -1
    if m > MAX_TRIPLES:
        _fail(path, "triple_sample", f"{m} triples; at most {MAX_TRIPLES}")
    for name, arr in (("triple_sample", rec.triple_samples), ("triple_state", rec.triple_states),
                      ("triple_gl", rec.triple_gl)):
        if arr.ndim != 1 or len(arr) != m or not np.issubdtype(arr.dtype, np.integer):
            _fail(path, name, f"expected an integer array of shape ({max(m, 0)},); got {arr.dtype} {arr.shape}")
    for name, arr in (("triple_type", rec.triple_types), ("truth_contact", rec.truth_contacts)):
        if arr is not None and (arr.ndim != 1 or len(arr) != m or arr.dtype.kind != "U"):
            _fail(path, name, f"expected a string array of shape ({m},); got {arr.dtype} {arr.shape}")
    if m and (rec.triple_samples.min() < 1 or rec.triple_samples.max() >= n):
        _fail(path, "triple_sample", f"sample index outside 1..{n - 1}")
    if np.any(np.diff(rec.triple_samples) < 0):
        _fail(path, "triple_sample", "triples are not in time order")
    count, prev = 0, meta.free_state
    held: list[str] = []
    seen: dict[int, tuple[int, list[str]]] = {meta.free_state: (-1, [])}

    def bad(name: str, i: int, message: str):
        if lines is not None:
            _fail(path, f"line {lines[1][i]}, columns state/gl/ct", message)
        _fail(path, name, f"triple {i} (sample {int(rec.triple_samples[i])}): {message}")

    for i in range(m):
        state, gl, ct = int(rec.triple_states[i]), int(rec.triple_gl[i]), str(rec.triple_types[i])
        if gl not in (-1, 1):
            bad("triple_gl", i, f"gl must be +1 or -1, got {gl}")
        if not ContactType.known(ct):
            bad("triple_type", i, f"unknown constraint type {_short(repr(ct))}")
        if not 1 <= state <= STATE_MAX:
            bad("triple_state", i, f"state ids are in 1..{STATE_MAX}, got {state}")
        if state == prev:
            bad("triple_state", i, f"state {state} repeats the previous state; a triple is a change")
        count += gl
        if count < 0:
            bad("triple_gl", i, "loses a constraint in the free state")
        if gl > 0:
            held.append(ct)
        elif ct in held:
            held.remove(ct)
        else:
            bad("triple_type", i, f"loses a {ct} constraint but state {prev} holds none "
                                  f"(it holds {', '.join(sorted(held)) or 'nothing'})")
        if (state == meta.free_state) != (count == 0):
            bad("triple_state", i, f"state {state} with {count} constraints is inconsistent "
                                   f"with the free state {meta.free_state}")
        first, types = seen.setdefault(state, (i, sorted(held)))
        if len(types) != count:
            bad("triple_state", i, f"state {state} had {len(types)} constraints before, "
                                   f"{count} now; one-constraint changes do not add up")
        if types != sorted(held):
            bad("triple_type", i, f"state {state} holds constraints of types {', '.join(sorted(held))} here "
                                  f"but {', '.join(types)} {'at the start' if first < 0 else f'at triple {first}'}")
        prev = state
    last = prev
    if not meta.incomplete and last != meta.goal_state:
        field_name = "triple_state" if lines is None or not m else f"line {lines[1][-1]}, columns state/gl/ct"
        _fail(path, field_name, f"the last state is {last}, not the goal {meta.goal_state}; "
                                "set metadata.incomplete if the demonstration stopped short")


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
                _fail(path, "header", f"column {c} appears {header.count(c)} times")
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            _fail(path, "header", f"missing column(s) {', '.join(missing)} (expected {', '.join(CSV_COLUMNS)})")
        col = {c: header.index(c) for c in CSV_COLUMNS}
        for row in reader:
            line = reader.line_num
            if not row:
                continue  # a blank line
            if len(row) < len(header):
                _fail(path, f"line {line}, column {header[len(row)] or len(row) + 1}",
                      f"missing field (the row has {len(row)} fields, the header {len(header)})")
            if len(row) > len(header):
                _fail(path, f"line {line}, column {len(header) + 1}",
                      f"extra field {_short(repr(row[len(header)]), 40)} beyond the header's {len(header)} columns")
            cells = [row[col[c]].strip() for c in CSV_COLUMNS]
            if any(cells[:8]):
                values.extend(_csv_number(v, c, path, line) for c, v in zip(CSV_COLUMNS[:8], cells[:8], strict=True))
                sample_lines.append(line)
            elif any(cells[8:]) and not sample_lines:
                _fail(path, f"line {line}", "an event row with no sample before it")
            if any(cells[8:]):
                triples.append(_csv_triple(cells[8:], path, line, len(sample_lines) - 1))
                triple_lines.append(line)
    except csv.Error as exc:
        raise InputError(f"not valid CSV ({exc})", source=path, field=f"line {reader.line_num}") from None
    if len(sample_lines) < 2:
        _fail(path, "rows", "need at least two samples")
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
    _validate(rec, path, lines=(sample_lines, triple_lines))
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
        _fail(path, where, f"expected a number, got {_short(repr(cell), 40)}")
    bound = _CSV_BOUNDS[column]
    return finite_float(value, source=path, field=where, lo=-bound, hi=bound)


def _csv_triple(cells: list[str], path, line: int, sample: int) -> tuple[int, int, int, str]:
    if not all(cells):
        _fail(path, f"line {line}, columns state/gl/ct", "fill all three or none")
    try:
        state, gl = int(cells[0]), int(cells[1])
    except ValueError:
        _fail(path, f"line {line}, columns state/gl",
              f"expected integers, got {_short(repr(cells[0]), 30)}, {_short(repr(cells[1]), 30)}")
    integer(state, source=path, field=f"line {line}, column state", lo=1, hi=STATE_MAX)
    if gl not in (-1, 1):
        _fail(path, f"line {line}, column gl", f"gl must be +1 or -1, got {gl}")
    if not ContactType.known(cells[2]):
        _fail(path, f"line {line}, column ct", f"unknown constraint type {_short(repr(cells[2]), 30)} "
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

"""Reading an ``.npz`` archive defensively: only the members asked for, each checked before it is read.

The file is opened as a zip archive and each member's ``.npy`` header parsed and checked against
what the member holds before its data is read: no object dtypes, at most :data:`MAX_MEMBER_BYTES`
per member and :data:`MAX_TOTAL_BYTES` in all, and a deflated member at most
:data:`DEFLATE_MAX_RATIO` times its compressed size. Every failure is an :class:`InputError`
naming the file and the member (:mod:`.recording` reads recordings this way).
"""

from __future__ import annotations

import io
import math
import os
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..errors import InputError
from .recording_checks import short_text

#: Largest uncompressed member [bytes] (8 million samples of ``pose``).
MAX_MEMBER_BYTES = 256 * 1024 * 1024
#: Largest uncompressed sum of the members read [bytes].
MAX_TOTAL_BYTES = 512 * 1024 * 1024
#: Deflate cannot compress better than about 1032:1, so a member claiming more is damaged.
DEFLATE_MAX_RATIO = 1032
#: Longest ``.npy`` header read (numpy's own limit).
MAX_NPY_HEADER = 10_000


def read_members(path: Path, members) -> dict[str, np.ndarray]:
    """The ``members`` (names without ``.npy``) that the ``.npz`` at ``path`` holds, each checked
    before it is read; a missing one is left out, for the caller to name.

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
            raise InputError(f"not a readable .npz recording (damaged zip archive: {short_text(exc)})",
                             source=path) from None
        arrays, total = {}, 0
        with archive:
            for key in members:
                info = archive.NameToInfo.get(f"{key}.npy")
                if info is None:
                    continue  # a missing member is the caller's to name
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
                    raise InputError(f"cannot read this member ({short_text(exc)})", source=path, field=key) from None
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
        raise InputError(f"not a valid .npy header ({short_text(exc)})", source=path, field=key) from None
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

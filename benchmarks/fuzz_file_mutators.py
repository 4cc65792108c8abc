"""Mutators of recordings (.npz), CSV imports and geometry YAML for fuzzing pbd-drake's file loaders.

The loaders are those of :mod:`pbd_drake.demonstration.recording` and :mod:`pbd_drake.task.geometry`.
Each mutator is a plain function ``(data: bytes, rng: numpy.random.Generator) -> bytes`` that
returns its input unchanged if it cannot parse it. :data:`NPZ_MUTATORS`, :data:`CSV_MUTATORS`
and :data:`YAML_MUTATORS` gather them with the byte-level ones of ``fuzz_mutators.py`` (beside
this file: ``flip_bits``, ``truncate``, ``insert_token``); :func:`mutate_file` applies a few of
one list; :func:`recording_csv` is a valid CSV import to start from. Used by
tests/test_fuzz_file_loaders.py (which adds this folder to ``sys.path``) and
``benchmarks/fuzz_loaders.py``.
"""

from __future__ import annotations

import io as _io
import re as _re
import struct as _struct
import warnings as _warnings
import zipfile as _zipfile

import numpy as _np
from fuzz_mutators import flip_bits, insert_token, truncate

_CSV_BAD_UTF8 = (b"\xff", b"\xfe", b"\xc3", b"\xe2\x82", b"\xed\xa0\x80", b"\x80", b"\xc0\xaf")
_UTF8_BOM = b"\xef\xbb\xbf"


def _unchanged_if_unreadable(mutator):
    """A file-aware mutator that returns its input unchanged when it cannot parse it (as the JSON ones do)."""
    def wrapped(data: bytes, rng) -> bytes:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")  # e.g. zipfile's "Duplicate name", wanted here
            try:
                return mutator(data, rng)
            except Exception:  # noqa: BLE001 - fuzzing tool: an earlier mutation broke the structure
                return data

    wrapped.__name__, wrapped.__doc__ = mutator.__name__, mutator.__doc__
    return wrapped


# ----- .npz -------------------------------------------------------------------------------

def _npz_arrays(data: bytes) -> dict:
    with _np.load(_io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _npz_bytes(arrays: dict, rng) -> bytes:
    buf = _io.BytesIO()
    (_np.savez_compressed if rng.random() < 0.5 else _np.savez)(buf, **arrays)
    return buf.getvalue()


def _npz_bad_array(a, rng):
    """``a`` with one thing wrong: its shape, its dtype, a NaN/inf, huge values, or nothing in it."""
    choice = int(rng.integers(0, 10))
    if choice == 0 and a.ndim:
        return a[..., :-1] if a.ndim > 1 else a[:-1]            # a column or a sample short
    if choice == 1:
        return a.T if a.ndim > 1 else a.reshape(-1, 1)          # transposed / one more axis
    if choice == 2:
        return a.astype(str)                                     # strings where numbers go
    if choice == 3:
        kinds = (_np.int8, _np.uint64, _np.float16, _np.complex128, _np.bool_, _np.longdouble)
        with _np.errstate(all="ignore"):
            try:
                return a.astype(kinds[int(rng.integers(0, len(kinds)))])
            except (ValueError, TypeError):
                return a.astype(str)
    if choice in (4, 5) and a.size and a.dtype.kind in "fiu":
        b = a.astype(float).copy()
        b.flat[int(rng.integers(0, b.size))] = (_np.nan, _np.inf, -_np.inf, 1e308)[int(rng.integers(0, 4))]
        return b
    if choice == 6 and a.size and a.dtype.kind in "fiu":
        return a.astype(float) * 10.0 ** float(rng.choice((6, 150, 300)))
    if choice == 7:
        return _np.zeros((0,) + a.shape[1:], dtype=a.dtype)    # empty
    if choice == 8 and a.size and a.dtype.kind in "iu":
        b = a.astype(_np.int64).copy()
        b.flat[int(rng.integers(0, b.size))] = int(rng.choice((0, -1, 2**31, 2**62)))
        return b
    return _np.array(a.flat[0] if a.size else 0)                # a scalar


@_unchanged_if_unreadable
def npz_replace_member(data: bytes, rng) -> bytes:
    """One member's array replaced by a wrong shape, dtype, NaN/inf, huge or empty one."""
    arrays = _npz_arrays(data)
    key = sorted(arrays)[int(rng.integers(0, len(arrays)))]
    arrays[key] = _npz_bad_array(arrays[key], rng)
    return _npz_bytes(arrays, rng)


@_unchanged_if_unreadable
def npz_drop_member(data: bytes, rng) -> bytes:
    """One member left out."""
    arrays = _npz_arrays(data)
    arrays.pop(sorted(arrays)[int(rng.integers(0, len(arrays)))])
    return _npz_bytes(arrays, rng)


@_unchanged_if_unreadable
def npz_edit_metadata(data: bytes, rng) -> bytes:
    """The metadata JSON with a field dropped, retyped, or the text damaged."""
    import json

    arrays = _npz_arrays(data)
    text = str(arrays["metadata"])
    meta = json.loads(text)
    key = sorted(meta)[int(rng.integers(0, len(meta)))]
    choice = int(rng.integers(0, 5))
    if choice == 0:
        del meta[key]
    elif choice == 1:
        meta[key] = [None, "x", 1e300, -7, True, {"a": 1}, [1, "2"]][int(rng.integers(0, 7))]
    elif choice == 2:
        meta["unknown_" + key] = 1
    if choice <= 2:
        text = json.dumps(meta)
    elif choice == 3:
        text = text.replace("0.00025", "NaN", 1).replace("120.0", "1e999", 1)
    else:
        cut = int(rng.integers(0, len(text)))
        text = text[:cut] + "[{" * int(rng.integers(1, 200)) + text[cut:]
    arrays["metadata"] = _np.array(text)
    return _npz_bytes(arrays, rng)


@_unchanged_if_unreadable
def npz_add_member(data: bytes, rng) -> bytes:
    """A member added: random bytes, or a .npy header claiming a huge array; under a new name or,
    sometimes, a second member under a known name (zip readers take the last)."""
    buf = _io.BytesIO(data)
    with _zipfile.ZipFile(buf, "a", _zipfile.ZIP_DEFLATED) as z:
        body = rng.bytes(int(rng.integers(0, 4096)))
        if rng.random() < 0.5:
            body = _npz_npy_header((2**40,), "<f8") + body
        names = z.namelist()
        name = names[int(rng.integers(len(names)))] if rng.random() < 0.2 else f"extra{int(rng.integers(100))}.npy"
        z.writestr(name, body)
    return buf.getvalue()


def _npz_npy_header(shape, descr: str, fortran: bool = False) -> bytes:
    text = f"{{'descr': {descr!r}, 'fortran_order': {fortran}, 'shape': {tuple(shape)!r}, }}"
    text += " " * (-(len(text) + 11) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + _struct.pack("<H", len(text)) + text.encode("latin1")


def _npz_rewrite_members(data: bytes, edit) -> bytes:
    """The archive with ``edit(name, member bytes) -> bytes`` applied to each member."""
    out = _io.BytesIO()
    with _zipfile.ZipFile(_io.BytesIO(data)) as zin, _zipfile.ZipFile(out, "w", _zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, edit(info.filename, zin.read(info)))
    return out.getvalue()


@_unchanged_if_unreadable
def npz_claim_huge_shape(data: bytes, rng) -> bytes:
    """One member's .npy header rewritten to claim a huge (or negative, or odd) shape or dtype; data kept."""
    names = sorted(_zipfile.ZipFile(_io.BytesIO(data)).namelist())
    target = names[int(rng.integers(0, len(names)))]
    shapes = ((2**40, 4), (2**62,), (-1, 4), (10**30,), (0,), (4357, 4, 2**20), ())
    descrs = ("<f8", "<U1000000000", "|O", "<f8", ">f8", "|V8", "<c16", "[('a', '<f8')]")

    def edit(name, body):
        if name != target:
            return body
        major = body[6:7]
        hlen = _struct.unpack("<H", body[8:10])[0] if major == b"\x01" else _struct.unpack("<I", body[8:12])[0]
        rest = body[10 + hlen:] if major == b"\x01" else body[12 + hlen:]
        descr = descrs[int(rng.integers(0, len(descrs)))]
        if descr.startswith("["):
            header = _npz_npy_header(shapes[int(rng.integers(0, len(shapes)))], "<f8").replace(b"'<f8'", descr.encode())
            return header + rest
        return _npz_npy_header(shapes[int(rng.integers(0, len(shapes)))], descr, bool(rng.random() < 0.2)) + rest

    return _npz_rewrite_members(data, edit)


@_unchanged_if_unreadable
def npz_claim_member_size(data: bytes, rng) -> bytes:
    """The central directory's sizes of one member (uncompressed, compressed or both) changed."""
    raw = bytearray(data)
    eocd = raw.rfind(b"PK\x05\x06")
    if eocd < 0:
        return data
    entries, at = _struct.unpack_from("<H", raw, eocd + 10)[0], _struct.unpack_from("<I", raw, eocd + 16)[0]
    pick = int(rng.integers(0, max(entries, 1)))
    for e in range(entries):
        if at + 46 > len(raw):
            break
        n, m, k = _struct.unpack_from("<HHH", raw, at + 28)
        if e == pick:
            size = int(rng.choice((0, 1, 2**20, 2**31, 2**32 - 1)))
            _struct.pack_into("<I", raw, at + (20 if rng.random() < 0.3 else 24), size)
        at += 46 + n + m + k
    return bytes(raw)


@_unchanged_if_unreadable
def npz_corrupt_member_data(data: bytes, rng) -> bytes:
    """Bytes flipped inside one member's stored data (a bad CRC, a broken deflate stream)."""
    raw = bytearray(data)
    with _zipfile.ZipFile(_io.BytesIO(data)) as z:
        infos = z.infolist()
        info = infos[int(rng.integers(0, len(infos)))]
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    if info.compress_size:
        for i in rng.integers(start, start + info.compress_size, int(rng.integers(1, 4))):
            if i < len(raw):
                raw[i] ^= int(rng.integers(1, 256))
    return bytes(raw)


NPZ_MUTATORS = (npz_replace_member, npz_drop_member, npz_edit_metadata, npz_add_member, npz_claim_huge_shape,
                npz_claim_member_size, npz_corrupt_member_data, flip_bits, truncate, insert_token)


# ----- CSV --------------------------------------------------------------------------------

def _csv_rows(data: bytes) -> list[list[str]]:
    text = data.decode("utf-8", "surrogateescape")
    return [line.split(",") for line in text.split("\n")]


def _csv_bytes(rows) -> bytes:
    return "\n".join(",".join(r) for r in rows).encode("utf-8", "surrogateescape")


def _csv_pick_row(rows, rng, header: bool = False) -> int:
    return int(rng.integers(0 if header else 1, len(rows))) if len(rows) > 1 else 0


@_unchanged_if_unreadable
def csv_drop_cell(data: bytes, rng) -> bytes:
    """One cell removed from a row (a short row)."""
    rows = _csv_rows(data)
    r = rows[_csv_pick_row(rows, rng)]
    if r:
        r.pop(int(rng.integers(0, len(r))))
    return _csv_bytes(rows)


@_unchanged_if_unreadable
def csv_duplicate_cell(data: bytes, rng) -> bytes:
    """One cell repeated in its row (a long row, the cells after it shifted)."""
    rows = _csv_rows(data)
    r = rows[_csv_pick_row(rows, rng)]
    if r:
        i = int(rng.integers(0, len(r)))
        r.insert(i, r[i])
    return _csv_bytes(rows)


@_unchanged_if_unreadable
def csv_append_cells(data: bytes, rng) -> bytes:
    """Extra fields at the end of a row."""
    rows = _csv_rows(data)
    rows[_csv_pick_row(rows, rng)].extend(["9"] * int(rng.integers(1, 4)))
    return _csv_bytes(rows)


_CSV_CELL_VALUES = ("", " ", "nan", "NaN", "inf", "-inf", "1e999", "-1e150", "1e6", "x", "1_0", "0x10", "+1", "-0",
                "9" * 400, "1" * 5000, "hve", "bev_left", "0", "-1", "2", '"', '"3"', "\x00", "\t1", "１")


@_unchanged_if_unreadable
def csv_replace_cell(data: bytes, rng) -> bytes:
    """One cell (header included) replaced by an odd value: empty, NaN, inf, huge, a word, a quote, ..."""
    rows = _csv_rows(data)
    r = rows[_csv_pick_row(rows, rng, header=rng.random() < 0.1)]
    if r:
        r[int(rng.integers(0, len(r)))] = _CSV_CELL_VALUES[int(rng.integers(0, len(_CSV_CELL_VALUES)))]
    return _csv_bytes(rows)


@_unchanged_if_unreadable
def csv_swap_cells(data: bytes, rng) -> bytes:
    """Two cells of one row exchanged (a state in the gl column, a word in a number's)."""
    rows = _csv_rows(data)
    r = rows[_csv_pick_row(rows, rng)]
    if len(r) > 1:
        i, j = rng.choice(len(r), 2, replace=False)
        r[i], r[j] = r[j], r[i]
    return _csv_bytes(rows)


@_unchanged_if_unreadable
def csv_duplicate_row(data: bytes, rng) -> bytes:
    """One row repeated (time no longer increasing, or a state repeating)."""
    rows = _csv_rows(data)
    i = _csv_pick_row(rows, rng)
    rows.insert(i, list(rows[i]))
    return _csv_bytes(rows)


@_unchanged_if_unreadable
def csv_drop_row(data: bytes, rng) -> bytes:
    """One row removed (the header too, sometimes)."""
    rows = _csv_rows(data)
    rows.pop(_csv_pick_row(rows, rng, header=rng.random() < 0.1))
    return _csv_bytes(rows)


@_unchanged_if_unreadable
def csv_insert_bom(data: bytes, rng) -> bytes:
    """A UTF-8 byte-order mark at the start (as spreadsheets write it) or, rarely, elsewhere."""
    if rng.random() < 0.7:
        return _UTF8_BOM + data
    at = int(rng.integers(0, len(data) + 1))
    return data[:at] + _UTF8_BOM + data[at:]


@_unchanged_if_unreadable
def csv_insert_bad_bytes(data: bytes, rng) -> bytes:
    """Bytes that are not UTF-8 inserted anywhere."""
    at = int(rng.integers(0, len(data) + 1))
    return data[:at] + _CSV_BAD_UTF8[int(rng.integers(0, len(_CSV_BAD_UTF8)))] + data[at:]


@_unchanged_if_unreadable
def csv_line_ends(data: bytes, rng) -> bytes:
    """Line ends changed to ``\\r\\n`` or ``\\r``, or a blank line inserted."""
    choice = int(rng.integers(0, 3))
    if choice == 0:
        return data.replace(b"\n", b"\r\n")
    if choice == 1:
        return data.replace(b"\n", b"\r")
    at = data.find(b"\n", int(rng.integers(0, max(len(data), 1))))
    return data if at < 0 else data[:at] + b"\n" + data[at:]


CSV_MUTATORS = (csv_drop_cell, csv_duplicate_cell, csv_append_cells, csv_replace_cell, csv_swap_cells,
                csv_duplicate_row, csv_drop_row, csv_insert_bom, csv_insert_bad_bytes, csv_line_ends,
                flip_bits, truncate)


# ----- YAML -------------------------------------------------------------------------------

_YAML_KEY_LINE = _re.compile(rb"^( *)([A-Za-z_]\w*):(.*)$", _re.MULTILINE)


def _yaml_key_lines(data: bytes):
    return list(_YAML_KEY_LINE.finditer(data))


@_unchanged_if_unreadable
def yaml_duplicate_key(data: bytes, rng) -> bytes:
    """A ``key: value`` line repeated right after itself (or with another value)."""
    lines = _yaml_key_lines(data)
    if not lines:
        return data
    m = lines[int(rng.integers(0, len(lines)))]
    copy = m.group(0) if rng.random() < 0.5 else m.group(1) + m.group(2) + b": 1"
    return data[:m.end()] + b"\n" + copy + data[m.end():]


@_unchanged_if_unreadable
def yaml_nest_deeply(data: bytes, rng) -> bytes:
    """A value replaced by brackets nested 10 to 100 000 deep (flow or block style)."""
    lines = [m for m in _yaml_key_lines(data) if m.group(3).strip()]
    if not lines:
        return data
    m = lines[int(rng.integers(0, len(lines)))]
    depth = int(10 ** rng.uniform(1, 5))
    value = b"[" * depth + b"]" * depth if rng.random() < 0.7 else b"{a: " * depth + b"1" + b"}" * depth
    return data[:m.start(3)] + b" " + value + data[m.end(3):]


_YAML_VALUES = (b"[]", b"{}", b"~", b"null", b"yes", b"true", b"'200.0'", b".inf", b"-.inf", b".nan", b"1e400",
                b"9" * 400, b"9" * 5000, b"2001-12-14", b"!!timestamp junk", b"!!binary aGVsbG8=", b"!!int x",
                b"!!float y", b"&a 1", b"*nowhere", b"[1, 2]", b"{y: 1}", b"-1e-320", b"0x1F", b"1:30:00",
                b"!!python/object/apply:os.system ['true']", b"!!set {a, b}", b"\"\\x00\"", b"|\n  text")


@_unchanged_if_unreadable
def yaml_swap_value_type(data: bytes, rng) -> bytes:
    """A value replaced by one of another type: a list, a mapping, null, a bool, a string, .inf, a tag, ..."""
    lines = [m for m in _yaml_key_lines(data) if m.group(3).strip()]
    if not lines:
        return data
    m = lines[int(rng.integers(0, len(lines)))]
    value = _YAML_VALUES[int(rng.integers(0, len(_YAML_VALUES)))]
    comment = m.group(3).find(b"#")
    tail = m.group(3)[comment:] if comment >= 0 and rng.random() < 0.5 else b""
    return data[:m.start(3)] + b" " + value + (b"  " + tail if tail else b"") + data[m.end(3):]


_YAML_NUMBER = _re.compile(rb"-?\d+\.\d+(?:e-?\d+)?")


@_unchanged_if_unreadable
def yaml_perturb_number(data: bytes, rng) -> bytes:
    """One number in the file scaled, negated, made huge or tiny (vertices, masses, tolerances)."""
    nums = list(_YAML_NUMBER.finditer(data))
    if not nums:
        return data
    m = nums[int(rng.integers(0, len(nums)))]
    v = float(m.group())
    new = (v * float(rng.uniform(0.5, 1.5)), -v, v * 1e150, v * 1e-30, 0.0, v + 1e-13)[int(rng.integers(0, 6))]
    return data[:m.start()] + repr(new).encode() + data[m.end():]


@_unchanged_if_unreadable
def yaml_drop_or_repeat_line(data: bytes, rng) -> bytes:
    """One line removed, repeated, or re-indented by a few spaces or a tab."""
    lines = data.split(b"\n")
    i = int(rng.integers(0, len(lines)))
    choice = int(rng.integers(0, 3))
    if choice == 0:
        lines.pop(i)
    elif choice == 1:
        lines.insert(i, lines[i])
    else:
        lines[i] = (b"\t" if rng.random() < 0.3 else b" " * int(rng.integers(1, 5))) + lines[i]
    return b"\n".join(lines)


@_unchanged_if_unreadable
def yaml_aliases(data: bytes, rng) -> bytes:
    """A "billion laughs" of anchors and aliases appended, or a merge key into a mapping."""
    if rng.random() < 0.5:
        lines = [b"l0: &l0 [x, x, x, x, x, x, x, x, x, x]"]
        for i in range(1, int(rng.integers(2, 10))):
            lines.append(b"l%d: &l%d [" % (i, i) + b", ".join([b"*l%d" % (i - 1)] * 10) + b"]")
        return data + b"\n" + b"\n".join(lines) + b"\n"
    return data.replace(b"drake:\n", b"base: &base {friction: 0.5}\ndrake:\n  <<: *base\n", 1)


YAML_MUTATORS = (yaml_duplicate_key, yaml_nest_deeply, yaml_swap_value_type, yaml_perturb_number,
                 yaml_drop_or_repeat_line, yaml_aliases, csv_insert_bad_bytes, csv_insert_bom, flip_bits,
                 truncate)


def recording_csv(rec, samples: int = 300) -> bytes:
    """The first ``samples`` samples of ``rec`` as the CSV that ``import-csv`` reads (with ``--incomplete``)."""
    from pbd_drake.demonstration.recording import CSV_COLUMNS

    rows = [",".join(CSV_COLUMNS)]
    triples: dict[int, list[str]] = {}
    for s, state, gl, ct in zip(rec.triple_samples, rec.triple_states, rec.triple_gl, rec.triple_types, strict=True):
        triples.setdefault(int(s), []).append(f"{int(state)},{int(gl)},{ct}")
    for i in range(samples):
        data = ",".join(repr(float(v)) for v in (rec.t[i], *rec.pose[i], *rec.wrench[i]))
        events = triples.get(i, [",,"])
        rows.append(f"{data},{events[0]}")
        rows.extend("," * 8 + e for e in events[1:])
    return ("\n".join(rows) + "\n").encode()


def mutate_file(data: bytes, rng, mutators, rounds: int | None = None) -> bytes:
    """``rounds`` (default 1 to 3) of ``mutators`` (one of the lists above) chosen at random, applied in turn."""
    for _ in range(int(rng.integers(1, 4)) if rounds is None else rounds):
        data = mutators[int(rng.integers(len(mutators)))](data, rng)
    return data

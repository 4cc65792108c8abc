"""The recording format: round trip, and a clear error for each kind of malformed file."""

import json

import numpy as np
import pytest

from pbd_drake.demonstration.recording import (bundled_recordings_dir,
                                               import_csv, load_recording, load_recordings)
from pbd_drake.errors import InputError


@pytest.fixture(scope="module")
def good_file():
    return sorted(bundled_recordings_dir().glob("*.npz"))[0]


@pytest.fixture()
def arrays(good_file):
    with np.load(good_file, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def test_bundled_set_loads_with_numpy_alone(good_file):
    with np.load(good_file, allow_pickle=False) as data:
        assert str(data["format"]) == "pbd_drake.recording" and int(data["version"]) == 1
        meta = json.loads(str(data["metadata"]))
        assert data["pose"].shape == (len(data["t"]), 4) and data["wrench"].shape == (len(data["t"]), 3)
        assert {"seed", "strategy", "pose_noise", "wrench_noise", "geometry_sha256"} <= set(meta)
    recs = load_recordings()
    assert [r.metadata.name for r in recs] == ["D1", "D2", "D3", "D4", "D5", "D6"]
    for r in recs:
        assert r.state_sequence()[0] == 2 and r.state_sequence()[-1] == 1
        assert not r.metadata.incomplete


def test_round_trip(tmp_path, good_file):
    rec = load_recording(good_file)
    out = rec.save(tmp_path / "copy.npz")
    back = load_recording(out)
    assert back.metadata == rec.metadata
    for key, value in rec.arrays().items():
        np.testing.assert_array_equal(back.arrays()[key], value)
    assert not list(tmp_path.glob(".*tmp"))


def _write(tmp_path, arrays):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    return path


def _meta(arrays, **change):
    meta = json.loads(str(arrays["metadata"]))
    meta.update(change)
    for key in [k for k, v in change.items() if v is _DROP]:
        del meta[key]
    return np.array(json.dumps(meta))


_DROP = object()


def _edit(name):
    def drop(a, k):
        a.pop(k)

    edits = {
        "missing pose": (lambda a: drop(a, "pose"), "pose", "missing array"),
        "wrong format": (lambda a: a.update(format=np.array("something.else")), "format", "expected"),
        "newer version": (lambda a: a.update(version=np.array(9)), "version", "newer"),
        "metadata not JSON": (lambda a: a.update(metadata=np.array("{not json")), "metadata", "not valid JSON"),
        "metadata missing name": (lambda a: a.update(metadata=_meta(a, name=_DROP)), "metadata.name", "missing"),
        "metadata wrong type": (lambda a: a.update(metadata=_meta(a, seed="seven")), "metadata.seed", "wrong type"),
        "time not increasing": (lambda a: a["t"].__setitem__(5, a["t"][3]), "t", "not strictly increasing"),
        "pose wrong shape": (lambda a: a.update(pose=a["pose"][:, :3]), "pose", "shape"),
        "wrench not finite": (lambda a: a["wrench"].__setitem__((7, 1), np.nan), "wrench", "non-finite"),
        "gl not one": (lambda a: a["triple_gl"].__setitem__(0, 2), "triple_gl", "+1 or -1"),
        "unknown type": (lambda a: a.update(triple_type=np.array(["hvv"] * len(a["triple_type"]))),
                         "triple_type", "unknown constraint type"),
        "sample out of range": (lambda a: a["triple_sample"].__setitem__(-1, len(a["t"]) + 3), "triple_sample",
                                "outside"),
        "does not end in goal": (lambda a: [a.update({k: a[k][:-1]}) for k in
                                            ("triple_sample", "triple_state", "triple_gl", "triple_type",
                                             "truth_contact")], "triple_state", "not the goal"),
        "state repeats": (lambda a: a["triple_state"].__setitem__(1, a["triple_state"][0]), "triple_state",
                          "repeats"),
        "counts do not add up": (lambda a: a["triple_gl"].__setitem__(slice(None), np.abs(a["triple_gl"])),
                                 "triple_state", "constraints"),
        "first change is a loss": (lambda a: a["triple_gl"].__setitem__(0, -1), "triple_gl", "free state"),
    }
    return edits[name]


BAD = ["missing pose", "wrong format", "newer version", "metadata not JSON", "metadata missing name",
       "metadata wrong type", "time not increasing", "pose wrong shape", "wrench not finite", "gl not one",
       "unknown type", "sample out of range", "does not end in goal", "state repeats", "counts do not add up",
       "first change is a loss"]


@pytest.mark.parametrize("case", BAD)
def test_malformed_recordings_are_rejected(tmp_path, arrays, case):
    edit, field, words = _edit(case)
    edit(arrays)
    path = _write(tmp_path, arrays)
    with pytest.raises(InputError) as info:
        load_recording(path)
    msg = info.value.one_line()
    assert str(path) in msg and field in msg and words in msg, msg


def test_not_an_archive(tmp_path):
    path = tmp_path / "junk.npz"
    path.write_bytes(b"this is not a zip file")
    with pytest.raises(InputError, match="not a readable .npz"):
        load_recording(path)


def test_truncated_archive(tmp_path, good_file):
    path = tmp_path / "cut.npz"
    path.write_bytes(good_file.read_bytes()[:2000])
    with pytest.raises(InputError, match="not a readable .npz"):
        load_recording(path)


def test_incomplete_flag_allows_stopping_short(tmp_path, arrays):
    for k in ("triple_sample", "triple_state", "triple_gl", "triple_type", "truth_contact"):
        arrays[k] = arrays[k][:-1]
    arrays["metadata"] = _meta(arrays, incomplete=True)
    rec = load_recording(_write(tmp_path, arrays))
    assert rec.metadata.incomplete and rec.state_sequence()[-1] != 1


def test_invalid_recording_is_not_written(tmp_path, good_file):
    rec = load_recording(good_file)
    rec.t = rec.t[::-1].copy()
    with pytest.raises(InputError):
        rec.save(tmp_path / "never.npz")
    assert not list(tmp_path.iterdir())


CSV = """t,y,z,theta,delta,Fy,Fz,T,state,gl,ct
0.0,-0.05,0.0,0.0,0.0,0,0,0,,,
0.01,-0.04,0.0,0.0,0.0,0,0,0,,,
0.02,-0.03,0.0,0.0,0.0,0.1,0,0,5,1,hve
0.03,-0.03,0.0,0.0,0.0,0.1,0,0,,,
,,,,,,,,7,1,bve
0.04,-0.03,0.0,0.0,0.0,0.1,0,0,5,-1,bve
0.05,-0.03,0.0,0.0,0.0,0.1,0,0,2,-1,hve
"""


def test_csv_import(tmp_path):
    src = tmp_path / "mine.csv"
    src.write_text(CSV)
    rec = import_csv(src, incomplete=True)
    assert rec.state_sequence() == [2, 5, 7, 5, 2]
    assert list(rec.triple_samples) == [2, 3, 4, 5]
    assert rec.metadata.sample_rate_hz == pytest.approx(100.0)
    back = load_recording(rec.save(tmp_path / "mine.npz"))
    assert back.state_sequence() == rec.state_sequence()


@pytest.mark.parametrize("edit, field, words", [
    (lambda s: s.replace("t,y,z", "time,y,z"), "header", "missing column"),
    (lambda s: s.replace("0.01,-0.04", "0.01,abc"), "line 3, column y", "expected a number"),
    (lambda s: s.replace("5,1,hve", "5,,hve"), "line 4, columns state/gl/ct", "fill all three"),
    (lambda s: s.replace("7,1,bve", "7,x,bve"), "line 6, columns state/gl", "integers"),
])
def test_csv_errors(tmp_path, edit, field, words):
    src = tmp_path / "bad.csv"
    src.write_text(edit(CSV))
    with pytest.raises(InputError) as info:
        import_csv(src, incomplete=True)
    msg = info.value.one_line()
    assert str(src) in msg and field in msg and words in msg, msg

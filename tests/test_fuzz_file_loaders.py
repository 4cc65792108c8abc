"""Property tests: mutated recordings (.npz), CSV imports and geometry YAML files load cleanly or give
one InputError line, never another exception, never a hang, never a partial output file.

The mutators live in ``benchmarks/fuzz_file_mutators.py`` (shared with a longer fuzzing campaign); each
example draws one to three of them and a seed for their random choices. A guard turns an example
that runs for more than a minute into a failure (a hang), whatever the machine's speed.
"""

import contextlib
import io
import json
import signal
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbd_drake.cli import main
from pbd_drake.demonstration.recording import (
    bundled_recordings_dir,
    load_recording,
)
from pbd_drake.errors import InputError
from pbd_drake.task import default_geometry_path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import fuzz_file_mutators as fm

FUZZ = settings(max_examples=100, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
HANG_S = 60

RECORDING = (bundled_recordings_dir() / "D2.npz").read_bytes()
GEOMETRY = default_geometry_path().read_bytes()


CSV_SEED = fm.recording_csv(load_recording(bundled_recordings_dir() / "D1.npz"))


@contextlib.contextmanager
def no_hang(seconds: int = HANG_S):
    def stop(signum, frame):
        raise TimeoutError(f"an example ran for more than {seconds} s")

    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run_cli(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def assert_one_error_line(code, out, err, path):
    lines = err.strip().splitlines()
    assert code == 2 and out == "", (code, out, err)
    assert len(lines) == 1 and lines[0].startswith("pbd-drake: error: ") and "Traceback" not in err, err
    return lines[0]


def mutations(mutators):
    return st.tuples(st.lists(st.sampled_from(mutators), min_size=1, max_size=3), st.integers(0, 2**32 - 1))


def apply(data: bytes, plan) -> bytes:
    chosen, seed = plan
    rng = np.random.default_rng(seed)
    for mutator in chosen:
        data = mutator(data, rng)
    return data


def check_recording_bytes(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp, no_hang():
        path = Path(tmp) / "fuzzed.npz"
        path.write_bytes(data)
        try:
            rec = load_recording(path)
        except InputError as exc:
            assert exc.one_line().startswith(f"{path}: ") and "\n" not in exc.one_line()
            return
        assert rec.path == path and rec.pose.shape == (len(rec.t), 4) and np.isfinite(rec.pose).all()


def check_csv_bytes(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp, no_hang():
        src, out = Path(tmp) / "fuzzed.csv", Path(tmp) / "fuzzed.npz"
        src.write_bytes(data)
        code, stdout, stderr = run_cli("import-csv", src, "--out", out, "--incomplete")
        if code == 0:
            assert stdout.startswith(f"wrote {out}") and load_recording(out).path == out
            assert sorted(p.name for p in Path(tmp).iterdir()) == ["fuzzed.csv", "fuzzed.npz"]
        else:
            line = assert_one_error_line(code, stdout, stderr, src)
            assert str(src) in line or "--out" in line, line
            assert sorted(p.name for p in Path(tmp).iterdir()) == ["fuzzed.csv"], "a partial output file"


def check_geometry_bytes(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp, no_hang():
        path = Path(tmp) / "fuzzed.yaml"
        path.write_bytes(data)
        code, stdout, stderr = run_cli("task", "--geometry", path, "--json")
        if code == 0:
            assert json.loads(stdout)["schema_version"] == 1
        else:
            assert str(path) in assert_one_error_line(code, stdout, stderr, path)


@FUZZ
@given(mutations(fm.NPZ_MUTATORS))
def test_mutated_recordings_load_or_give_an_input_error(plan):
    check_recording_bytes(apply(RECORDING, plan))


@FUZZ
@given(mutations(fm.CSV_MUTATORS))
def test_mutated_csv_imports_or_gives_one_line_and_no_file(plan):
    check_csv_bytes(apply(CSV_SEED, plan))


@FUZZ
@given(mutations(fm.YAML_MUTATORS))
def test_mutated_geometry_loads_or_gives_one_line(plan):
    check_geometry_bytes(apply(GEOMETRY, plan))


@pytest.mark.parametrize("mutator", fm.NPZ_MUTATORS + fm.CSV_MUTATORS + fm.YAML_MUTATORS,
                         ids=lambda f: f.__name__)
def test_each_mutator_once(mutator):
    """Every mutator on its own, on every kind of file it is listed for (whatever Hypothesis drew)."""
    rng = np.random.default_rng(sum(map(ord, mutator.__name__)))
    if mutator in fm.NPZ_MUTATORS:
        check_recording_bytes(mutator(RECORDING, rng))
    if mutator in fm.CSV_MUTATORS:
        check_csv_bytes(mutator(CSV_SEED, rng))
    if mutator in fm.YAML_MUTATORS:
        check_geometry_bytes(mutator(GEOMETRY, rng))


def test_the_seeds_are_valid():
    check_recording_bytes(RECORDING)
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "seed.csv", Path(tmp) / "seed.npz"
        src.write_bytes(CSV_SEED)
        assert run_cli("import-csv", src, "--out", out, "--incomplete")[0] == 0
        assert len(load_recording(out).t) == 300
    assert run_cli("task", "--geometry", default_geometry_path(), "--json")[0] == 0

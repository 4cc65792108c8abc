"""Where trials run (`evaluation/backends.py`), the streamed rows file (`evaluation/rows_file.py`),
`evaluate --resume`, and the perturbation sweep.

The Ray tests need the ``ray`` extra and the Parquet ones the ``parquet`` extra; `make test`
installs both.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import ray

from pbd_drake.evaluation.backends import Backend
from pbd_drake.evaluation.monte_carlo import PerturbationModel, TrialRow, run_trials, trial_defaults

#: Fields a trial measures on the machine that ran it (wall and compute time), not results.
TIMINGS = {"wall_time_s", "computation_s"}


def results(rows) -> list[dict]:
    return [{k: v for k, v in r.to_dict().items() if k not in TIMINGS} for r in rows]


def evaluate(*args, check=True):
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "evaluate", *map(str, args)],
                         capture_output=True, text=True, check=False)
    if check:
        assert out.returncode == 0, out.stderr
    return out


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def processes_named(prefix: str) -> list[int]:
    """PIDs whose command line starts with ``prefix`` (Ray names a busy worker ``ray::<task>``)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if (entry / "cmdline").read_bytes().startswith(prefix.encode()):
                    pids.append(int(entry.name))
            except OSError:
                continue
    return pids


def kill_when(find, after_s: float = 0.0, timeout_s: float = 90.0) -> int:
    """SIGKILL the first process ``find()`` returns once there has been one for ``after_s``; its PID."""
    end, seen = time.monotonic() + timeout_s, None
    while time.monotonic() < end:
        pids = find()
        if pids and seen is None:
            seen = time.monotonic()
        if pids and time.monotonic() - seen >= after_s:
            os.kill(pids[0], signal.SIGKILL)
            return pids[0]
        time.sleep(0.1)
    raise AssertionError("no worker to kill appeared")


def in_thread(fn):
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("rows", fn()), daemon=True)
    thread.start()
    return thread, box


# ---------------------------------------------------------------------------------------
# the perturbation sweep's models
# ---------------------------------------------------------------------------------------

def test_a_scaled_model_draws_the_defaults_perturbation_scaled():
    assert PerturbationModel.scaled(1.0) == PerturbationModel()
    assert PerturbationModel.scaled(0.0) == PerturbationModel.none()
    one, two = PerturbationModel.scaled(1.0).sample(7), PerturbationModel.scaled(2.0).sample(7)
    assert np.allclose(two.left_support, 2 * np.array(one.left_support))
    assert np.allclose(two.grasp_offset, 2 * np.array(one.grasp_offset))
    assert two.grasp_stiffness - 1.0 == pytest.approx(2 * (one.grasp_stiffness - 1.0))
    assert PerturbationModel.scaled(4.0).grasp_stiffness == (pytest.approx(0.2), pytest.approx(1.8))
    assert PerturbationModel.scaled(4.0).backlash == (0.05, 3.0)         # a factor stays above 5 % of nominal
    with pytest.raises(ValueError):
        PerturbationModel.scaled(-1.0)


# ---------------------------------------------------------------------------------------
# backends
# ---------------------------------------------------------------------------------------

def test_ray_gives_the_process_pools_rows_seed_for_seed(learned, local_ray):
    config = replace(trial_defaults(), max_duration_s=2.0)
    pool = run_trials(learned[0], ["time"], 2, config, backend=Backend("process", jobs=2), first_seed=3)
    on_ray = run_trials(learned[0], ["time"], 2, config, backend=Backend("ray"), first_seed=3)
    assert [(r.preset, r.seed) for r in on_ray] == [("time", 3), ("time", 4)]
    assert results(on_ray) == results(pool)
    assert on_ray[0].perturbation != on_ray[1].perturbation and on_ray[0].monitor_samples > 0


def test_a_killed_process_worker_leaves_every_row_once(learned, capfd):
    import multiprocessing

    kwargs = {"config": replace(trial_defaults(), max_duration_s=3.0, perturbation=PerturbationModel.none())}
    reference = run_trials(learned[0], ["time"], 3, jobs=1, **kwargs)
    first_back = threading.Event()
    thread, box = in_thread(lambda: run_trials(learned[0], ["time"], 3, backend=Backend("process", jobs=2),
                                               progress=lambda *_: first_back.set(), **kwargs))
    # once the first trial is back, one worker is half-way through the second, the other starts the third
    assert first_back.wait(timeout=240)
    time.sleep(0.3)
    victim = kill_when(lambda: [p.pid for p in multiprocessing.active_children()])
    thread.join(timeout=300)
    assert not thread.is_alive() and victim
    assert "a worker process died" in capfd.readouterr().err          # the pool was restarted
    assert results(box["rows"]) == results(reference)                  # every row, once, as without the kill


def test_a_killed_ray_worker_leaves_every_row_once(learned, local_ray):
    kwargs = {"config": replace(trial_defaults(), max_duration_s=2.0, perturbation=PerturbationModel.none())}
    reference = run_trials(learned[0], ["time"], 3, jobs=1, **kwargs)
    thread, box = in_thread(lambda: run_trials(learned[0], ["time"], 3, backend=Backend("ray"), **kwargs))
    victim = kill_when(lambda: processes_named("ray::_ray_trial"))
    thread.join(timeout=300)
    assert not thread.is_alive() and victim
    assert results(box["rows"]) == results(reference)


def test_without_ray_the_ray_backend_is_one_clear_error(learned):
    code = ("import sys; sys.modules['ray'] = None; from pbd_drake.cli import main; "
            f"sys.exit(main(['evaluate', '--skill', {str(learned[0])!r}, '--backend', 'ray']))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines() == [("pbd-drake: error: --backend ray: Ray is not installed; install the "
                                                "extra with `pip install 'pbd_drake[ray]'` (or `pip install ray`)")]
    assert evaluate("--skill", learned[0], "--address", "auto", check=False).returncode == 2


# ---------------------------------------------------------------------------------------
# the rows file and --resume
# ---------------------------------------------------------------------------------------

def rows_in(path: Path) -> list[dict]:
    if path.suffix == ".parquet":       # read from one open file: the writer renames a new one into place
        if not path.exists():
            return []
        with open(path, "rb") as fh:
            return pq.read_table(fh).to_pylist()
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


@pytest.mark.parametrize("suffix", [".parquet", ".jsonl"])
def test_an_interrupted_evaluation_resumes_to_each_seed_once(learned, tmp_path, suffix):
    out = tmp_path / f"rows{suffix}"
    args = ["--skill", learned[0], "--presets", "time", "--trials", "4", "--max-duration", "1.5",
            "--perturbation", "none", "--jobs", "1", "--out", out]
    first = subprocess.Popen([sys.executable, "-m", "pbd_drake.cli", "evaluate", *map(str, args)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    end = time.monotonic() + 240
    while len(rows_in(out)) < 2 and time.monotonic() < end and first.poll() is None:
        time.sleep(0.1)
    first.send_signal(signal.SIGKILL)                   # the harshest stop: no clean-up runs
    first.wait()
    kept = rows_in(out)
    assert 2 <= len(kept) < 4, "the first run should be stopped part-way"
    if suffix == ".jsonl":
        with open(out, "a") as fh:
            fh.write('{"format": "pbd_drake.trial_row", "seed"')     # a line cut short by a crash
    refused = evaluate(*args, check=False)
    assert refused.returncode == 2 and "--resume" in refused.stderr       # never overwritten by mistake
    other = evaluate(*args, "--resume", "--monitor", "oracle", check=False)
    assert other.returncode == 2 and "monitor: record 1 ran with monitor 'learned'" in other.stderr
    done = json.loads(evaluate(*args, "--resume", "--json").stdout)
    rows = rows_in(out)
    assert sorted(r["seed"] for r in rows) == [0, 1, 2, 3]                 # each seed once
    assert rows[:len(kept)] == kept                                        # what finished stays as it was
    assert done["runs_made"] == 4 - len(kept) and done["presets"]["time"]["trials"] == 4
    assert all(r["format"] == "pbd_drake.trial_row" and r["schema_version"] == 1 for r in rows)
    assert {f.name for f in fields(TrialRow)} <= set(rows[0])
    if suffix == ".parquet":
        meta = json.loads(pq.read_schema(out).metadata[b"pbd_drake"])
        assert meta == {"format": "pbd_drake.trial_row", "schema_version": 1}


def test_a_sweep_gives_success_per_scale_and_a_row_per_trial(learned, tmp_path):
    out = tmp_path / "sweep.jsonl"
    d = json.loads(evaluate("--skill", learned[0], "--presets", "time", "--trials", "1", "--max-duration", "1",
                            "--perturbation-scale", "0,2", "--jobs", "2", "--out", out, "--json").stdout)
    assert [s["perturbation_scale"] for s in d["sweep"]] == [0.0, 2.0] and d["perturbation"] == "sweep"
    assert [s["perturbation"] for s in d["sweep"]] == ["none", "x2"]
    for s in d["sweep"]:
        assert s["presets"]["time"]["trials"] == 1 and s["perturbation_model"]["scale"] == s["perturbation_scale"]
    rows = rows_in(out)
    assert sorted(r["perturbation_scale"] for r in rows) == [0.0, 2.0]
    zero, two = sorted(rows, key=lambda r: r["perturbation_scale"])
    assert zero["perturbation"]["left_support"] == [0.0, 0.0, 0.0] and any(two["perturbation"]["left_support"])
    text = evaluate("--skill", learned[0], "--presets", "time", "--trials", "1", "--max-duration", "1",
                    "--perturbation-scale", "0,2", "--jobs", "2", "--out", tmp_path / "again.parquet").stdout
    assert "success against perturbation scale" in text and "x2" in text
    for bad, where in ((["--perturbation-scale", "1,-1"], "--perturbation-scale"),
                       (["--perturbation-scale", "1,1"], "--perturbation-scale"),
                       (["--perturbation-scale", "0,1", "--out", tmp_path / "x.json"], "--out"),
                       (["--perturbation-scale", "1", "--perturbation", "none"], "--perturbation-scale"),
                       (["--resume", "--out", tmp_path / "x.json"], "--resume")):
        refused = evaluate("--skill", learned[0], *bad, check=False)
        assert refused.returncode == 2 and where in refused.stderr and "Traceback" not in refused.stderr

"""Shared fixtures: the bundled task, one skill learned by the CLI once per session, and the
check that a recording reproduces another."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from filelock import FileLock

from pbd_drake.task import load_task

#: How far a re-simulated recording's floats may differ from the bundled one's (absolute, in the
#: arrays' SI units, and relative). The simulation is deterministic on one machine (identical to
#: the bit), but another processor's floating-point paths (vector widths in Eigen and the BLAS)
#: change the last bits: on the machine after the one that made them, 4e-13 m in D5's poses and
#: 3e-9 N in one of D1's wrench samples (the stiff contact amplifies), every PM triple the same.
#: A millionth is far below the sensors' noise (0.25 mm, 0.05 N) and far above those bits.
REPRODUCTION_TOLERANCE = 1e-6


def assert_reproduces(rec, ref):
    """``rec`` is ``ref`` again: the same metadata and PM triples exactly, the same samples to
    :data:`REPRODUCTION_TOLERANCE`."""
    assert rec.metadata == ref.metadata
    mine = rec.arrays()
    for key, value in ref.arrays().items():
        if np.asarray(value).dtype.kind == "f":
            np.testing.assert_allclose(mine[key], value, rtol=REPRODUCTION_TOLERANCE, atol=REPRODUCTION_TOLERANCE,
                                       err_msg=key)
        else:
            np.testing.assert_array_equal(mine[key], value, err_msg=key)


#: About how long the session's `learned` fixture takes beside another worker [s].
LEARN_SECONDS = 45.0


def _weight(item) -> float:
    """The ``seconds`` of an item's ``slow`` marker (about how long it takes beside another worker), else 0."""
    mark = item.get_closest_marker("slow")
    return float(mark.kwargs.get("seconds", 60.0)) if mark is not None else 0.0


def pytest_collection_modifyitems(config, items):
    """Order the tests for pytest-xdist's work stealing (`make test`: ``-n auto --dist worksteal``).

    Each worker is first sent an equal share of the list, in order, and then takes from the tail
    of the longest queue. The ``slow`` tests (a few minutes of the suite's ten) are dealt out to
    the workers' shares by module, the longest first, each to the share with the least so far,
    and run at the head of their share (the first share begins with a quick test that makes the
    session's learned skill); the quick ones fill the shares up and are stolen back and forth at
    the end. Without xdist the order is pytest's."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers < 2:
        return
    modules: dict[str, list] = {}
    for item in items:
        if _weight(item) > 0:
            modules.setdefault(item.module.__name__, []).append(item)
    shares = [[] for _ in range(workers)]
    loads = [0.0] * workers
    # the session's learned skill (made once, under a lock): learned first on one worker while
    # the others run slow tests, not by all of them at once when their slow tests end
    first = next((item for item in items if _weight(item) == 0 and "learned" in item.fixturenames), None)
    if first is not None:
        shares[0].append(first)
        loads[0] += LEARN_SECONDS
    for group in sorted(modules.values(), key=lambda g: -sum(map(_weight, g))):
        i = loads.index(min(loads))
        shares[i].extend(group)
        loads[i] += sum(map(_weight, group))
    quick = [item for item in items if _weight(item) == 0 and item is not first]
    ordered, left = [], len(items)
    for i, share in enumerate(shares):          # the scheduler's split: len(pending) // workers left
        size = max(left // (workers - i), len(share))
        take = size - len(share)
        ordered += share + quick[:take]
        quick = quick[take:]
        left -= size
    items[:] = ordered + quick


@pytest.fixture(scope="session")
def task():
    return load_task()


def _learn(folder):
    """``pbd-drake learn --out FOLDER/skill --weights 1,1,0,0 --json``; the JSON report is also
    kept as ``FOLDER/learn.json`` and stderr as ``FOLDER/learn.err``."""
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--out", str(folder / "skill"),
                          "--weights", "1,1,0,0", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    (folder / "learn.err").write_text(out.stderr)
    (folder / "learn.json").write_text(out.stdout)      # last: its presence says the skill is whole


@pytest.fixture(scope="session")
def learned(tmp_path_factory, worker_id):
    """One `pbd-drake learn --out FILE --weights 1,1,0,0 --json` run on the bundled demonstrations
    per test run: under pytest-xdist the first worker to ask learns it (with both cores, the
    monitor's stage in its second process) while the others wait on a file lock, and all read the
    same files (pytest-xdist's recipe for a session fixture made once).

    Returns ``(skill path, the JSON report, stderr)``.
    """
    if worker_id == "master":                            # no xdist: this process alone
        folder = tmp_path_factory.mktemp("skill")
        _learn(folder)
    else:                                                # the run's base folder, shared by its workers
        folder = tmp_path_factory.getbasetemp().parent / "learned-skill"
        with FileLock(str(folder) + ".lock"):
            if not (folder / "learn.json").is_file():
                folder.mkdir(exist_ok=True)
                _learn(folder)
    return folder / "skill", json.loads((folder / "learn.json").read_text()), (folder / "learn.err").read_text()


# the HDS systems' tests (test_hds_systems.py, test_dec_force_evidence.py; tests/hds_fixtures.py)
@pytest.fixture(scope="session")
def hds_learned():
    """The bundled set's recordings, learned C-space, demonstration spans, and a monitor trained on D1-D5."""
    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.learning import process_monitor as pm
    from pbd_drake.learning.partial_cspace import learn_cspace
    from pbd_drake.learning.paths import demonstration_spans

    recordings = load_recordings()
    cspace = learn_cspace(recordings)
    spans = demonstration_spans(recordings, cspace.thesis.numbered.states)
    monitor = pm.train(cspace.model, recordings[:5])
    return recordings, cspace, spans, monitor


@pytest.fixture(scope="session")
def two_commands(hds_learned):
    """Real learned commands for 916 (from 5, to 36634) and 36634 (from 916, to the goal)."""
    from pbd_drake.learning.command_set import CommandSet, synthesise

    _, cspace, spans, _ = hds_learned
    cs = synthesise(cspace.model, spans, only={(916, 5, 36634), (36634, 916, 1)})
    a, b = cs.commands[(916, 5, 36634)], cs.commands[(36634, 916, 1)]
    # as if the path started in 916: (916, None, 36634)
    rekeyed = CommandSet({(916, None, 36634): a, (36634, 916, 1): b}, {}, cs.position_parameters,
                         cs.force_parameters, cs.seed)
    return cspace.model, rekeyed, a, b

"""Shared fixtures: the bundled task, one skill learned by the CLI once per session, and the
check that a recording reproduces another."""

import json
import subprocess
import sys

import numpy as np
import pytest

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


@pytest.fixture(scope="session")
def task():
    return load_task()


@pytest.fixture(scope="session")
def learned(tmp_path_factory):
    """One `pbd-drake learn --out FILE --weights 1,1,0,0 --json` run on the bundled demonstrations.

    Returns ``(skill path, the JSON report, stderr)``.
    """
    folder = tmp_path_factory.mktemp("skill")
    out = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--out", str(folder / "skill"),
                          "--weights", "1,1,0,0", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return folder / "skill", json.loads(out.stdout), out.stderr

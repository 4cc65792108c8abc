"""Shared fixtures: the bundled task, and one skill learned by the CLI, once per session."""

import json
import subprocess
import sys

import pytest

from pbd_drake.task import load_task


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

"""Shared fixtures: the bundled task, loaded once per session."""

import pytest

from pbd_drake.task import load_task


@pytest.fixture(scope="session")
def task():
    return load_task()

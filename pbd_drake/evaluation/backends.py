"""Where Monte Carlo trials run: local worker processes (the default) or a Ray cluster.

A trial depends on its seed alone (:func:`.monte_carlo.run_trial`), so the backend decides only
where and when it runs, never what it gives: the rows are the same, seed for seed, on either.

- ``process``: a pool of ``jobs`` spawned worker processes on this machine (``jobs == 1``: in
  this process). A worker that dies (killed, out of memory) breaks the pool; the trials that
  had not come back are run again on a fresh pool, up to :data:`RESTARTS` times.
- ``ray``: one Ray task per trial on the cluster at ``address`` (``None``: a local instance is
  started; ``"auto"`` or ``"HOST:PORT"``: an existing cluster, as ``ray.init`` takes it). The
  skill file and the geometry file go once into the object store, so the workers need no
  shared file system, only pbd_drake installed. Ray runs a task again when the worker running
  it dies (``max_retries``); an exception raised by the trial itself is not retried.

Results reach the caller through ``on_done(spec, row)`` in the order trials finish.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import sys
import tempfile
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from ..errors import InputError

#: How many times the process backend restarts a broken pool before it gives up.
RESTARTS = 3
#: How many times Ray runs a trial again whose worker died.
RAY_RETRIES = 3


class TrialSpec(NamedTuple):
    """One trial, as :func:`.monte_carlo.run_trial` takes it (positional, picklable)."""

    skill_path: str
    preset: str
    seed: int
    config: object           # an ExecutionConfig, its perturbation model at the trial's scale
    geometry: str | None


@dataclass(frozen=True)
class Backend:
    """Where trials run.

    Attributes
    ----------
    kind : ``"process"`` or ``"ray"``
    jobs : int or None
        ``process``: worker processes (``None``: one per core); ``ray``: the most trials in
        flight at once (``None``: as many as the cluster takes).
    address : str or None
        ``ray`` only: the cluster (``None``: start a local instance; ``"auto"``, ``"HOST:PORT"``).
    """

    kind: str = "process"
    jobs: int | None = None
    address: str | None = None

    def __post_init__(self):
        if self.kind not in ("process", "ray"):
            raise ValueError(f"unknown backend {self.kind!r} (process or ray)")

    def describe(self) -> str:
        if self.kind == "process":
            return f"{self.jobs or os.cpu_count() or 1} worker process(es)"
        return f"Ray ({self.address or 'local instance'})"

    def run(self, work: list[TrialSpec], on_done: Callable) -> None:
        """Run every trial of ``work``; ``on_done(spec, row)`` as each comes back."""
        if not work:
            return
        if self.kind == "ray":
            _run_ray(work, on_done, self.address, self.jobs)
        else:
            _run_processes(work, on_done, self.jobs)


def _trial(spec: TrialSpec):
    from .monte_carlo import run_trial

    return run_trial(*spec)


def _run_processes(work: list[TrialSpec], on_done: Callable, jobs: int | None) -> None:
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(work)))
    if jobs == 1:
        for spec in work:
            on_done(spec, _trial(spec))
        return
    pending = list(work)
    for _attempt in range(RESTARTS + 1):
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(pending)), mp_context=multiprocessing.get_context("spawn"))
        try:
            futures = {pool.submit(_trial, spec): spec for spec in pending}
            for fut in as_completed(futures):
                try:
                    row = fut.result()
                except BrokenProcessPool:     # a worker died: run what has not come back on a new pool
                    print(f"a worker process died; running the {len(pending)} trial(s) that had not come back "
                          "again on new workers", file=sys.stderr, flush=True)
                    break
                pending.remove(futures[fut])
                on_done(futures[fut], row)
        except BaseException:                 # interrupted, or on_done failed: stop without waiting
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True, cancel_futures=True)
        if not pending:
            return
    raise RuntimeError(f"worker processes died {RESTARTS + 1} times; {len(pending)} trial(s) did not finish")


# ---------------------------------------------------------------------------------------
# Ray
# ---------------------------------------------------------------------------------------

def import_ray():
    """The ``ray`` module, or an :class:`InputError` that says how to install it."""
    try:
        import ray
    except ImportError:
        raise InputError("Ray is not installed; install the extra with `pip install 'pbd_drake[ray]'` "
                         "(or `pip install ray`)", source="--backend ray") from None
    return ray


def _cached_file(data: bytes, suffix: str) -> str:
    """``data`` as a file in this machine's temporary folder, named by its sha256 (written once)."""
    digest = hashlib.sha256(data).hexdigest()
    path = Path(tempfile.gettempdir()) / "pbd_drake_ray" / f"{digest}{suffix}"
    if not path.exists():
        from ..jsonfile import write_bytes

        write_bytes(path, data)
    return str(path)


def _ray_trial(skill: bytes, geometry: bytes | None, spec: TrialSpec):
    """On a Ray worker: the trial, with the skill and geometry files from the object store."""
    spec = spec._replace(skill_path=_cached_file(skill, ".json"),
                         geometry=None if geometry is None else _cached_file(geometry, ".yaml"))
    return _trial(spec)


def _run_ray(work: list[TrialSpec], on_done: Callable, address: str | None, jobs: int | None) -> None:
    ray = import_ray()
    if not ray.is_initialized():
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=False, logging_level="warning")
        except ConnectionError as exc:
            raise InputError(f"cannot reach a Ray cluster at {address} ({exc})", source="--address") from None
    remote = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, retry_exceptions=False)(_ray_trial)
    skills = {path: ray.put(Path(path).read_bytes()) for path in {s.skill_path for s in work}}
    geometries = {path: ray.put(Path(path).read_bytes()) for path in {s.geometry for s in work} if path is not None}
    queue, running = list(work), {}
    limit = jobs or len(work)
    try:
        while queue or running:
            while queue and len(running) < limit:
                spec = queue.pop(0)
                ref = remote.remote(skills[spec.skill_path],
                                    None if spec.geometry is None else geometries[spec.geometry], spec)
                running[ref] = spec
            ready, _ = ray.wait(list(running), num_returns=1)
            spec = running.pop(ready[0])
            on_done(spec, ray.get(ready[0]))
    finally:
        for ref in running:
            ray.cancel(ref, force=True)

"""One way to run independent jobs: in this process, in local worker processes, or on Ray.

Every executor has the same method, ``map(fn, jobs) -> [fn(job) for job in jobs]``, results
in job order, with a tqdm progress bar over finished jobs. A job that raises stops the map
(jobs not started yet are cancelled) with the job's own exception, noted with the job.
``fn`` must be a module-level function and each job picklable (they cross a process
boundary). Executors differ only in where ``fn`` runs:

- :class:`SerialExecutor`: in this process, one job after the other (``--workers 1``).
- :class:`LocalExecutor` (the default): a ``concurrent.futures.ProcessPoolExecutor`` of
  fresh worker processes (``spawn`` context, so no inherited PyBullet client or torch
  state), ``max_workers`` = the cores this process may use. No server to start. A worker
  ends as soon as the process that started it does, however that ends (``kill -9``
  included: :func:`stop_with_parent`), so no orphaned worker trains on holding a run lock.
- :class:`RayExecutor`: Ray tasks, one CPU each. ``ray="local"`` starts a Ray instance on
  this machine for the executor's lifetime; any other string is the address of a running
  cluster to join (``"auto"``, ``"ray://head:10001"``; see docs/ray.md).

Every job runs with one torch thread (:func:`one_torch_thread`), whichever executor runs it:
on a small CPU machine the workers are the parallelism, and a thread count that differed
between executors could change the float results of a training run.

Resuming is the job's business: a job writes its own outputs and skips work that is already
done, so rerunning a cut-off ``map`` redoes only the jobs that had not finished.

Use an executor as a context manager (``with make_executor(...) as ex:``) so its worker
processes or its Ray instance end with the block. The commands whose jobs go through an
executor (``toe-walker analyze``, ``tune-heights``, ``compare``) declare its two flags with
:func:`add_executor_flags`.

This module lives in ``toe_env`` (not ``agents``) so that the analysis grids of
:mod:`toe_env.analytic` can use it; :mod:`agents` imports it from here.
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import os
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing.connection import wait as wait_for_ready
from typing import Any

RAY_INSTALL = 'pip install ".[ray]"'


class ExecutorError(ValueError):
    """A bad executor setting (the message names the argument or flag)."""


def available_cores() -> int:
    """The number of cores this process may run on (its CPU affinity where the OS has it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


@contextlib.contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run the block with ``torch.set_num_threads(1)``, restoring the previous count after
    (in this process too, for :class:`SerialExecutor`, so the caller's setting survives)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def run_job(fn: Callable[[Any], Any], job: Any) -> Any:
    """``fn(job)`` with one torch thread: what every executor calls, in whichever process."""
    with one_torch_thread():
        return fn(job)


def stop_with_parent() -> None:
    """The initializer of :class:`LocalExecutor`'s workers: a daemon thread that ends this
    process (``os._exit``) as soon as its parent process is gone, however the parent ended
    (SIGKILL included, which runs no clean-up of the parent's). It waits on the parent's
    sentinel, the pipe from the parent that multiprocessing hands every ``spawn`` and
    ``forkserver`` child (``multiprocessing.parent_process().sentinel``): the kernel closes
    the parent's end when the parent dies, and the wait returns. Event-driven (no polling),
    on every OS, and independent of which of the parent's threads started the worker (unlike
    Linux's ``PR_SET_PDEATHSIG``, which fires when that thread ends). Does nothing in a
    process that multiprocessing did not start."""
    parent = multiprocessing.parent_process()
    if parent is None or parent.sentinel is None:
        return

    def watch(sentinel: int) -> None:
        wait_for_ready([sentinel])
        os._exit(1)

    threading.Thread(target=watch, args=(parent.sentinel,), name="stop-with-parent",
                     daemon=True).start()


def _progress(total: int, desc: str | None, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc or "jobs", unit="job", disable=not enabled,
                leave=False)


def _job_failed(i: int, job: Any, exc: BaseException) -> BaseException:
    """The job's own exception (so its type still tells the caller what went wrong, e.g. a
    ValueError for bad input), with a note naming the job's index and the job."""
    text = repr(job)
    if len(text) > 200:
        text = text[:200] + "..."
    if hasattr(exc, "add_note"):  # Python >= 3.11
        exc.add_note(f"(in job {i} of the executor's map: {text})")
    return exc


class SerialExecutor:
    """Runs each job in this process, in order. ``workers`` is 1."""

    name = "serial"
    workers = 1

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any], *, desc: str | None = None,
            progress: bool = True) -> list:
        jobs = list(jobs)
        results = []
        with _progress(len(jobs), desc, progress) as bar:
            for i, job in enumerate(jobs):
                try:
                    results.append(run_job(fn, job))
                except Exception as exc:
                    _job_failed(i, job, exc)
                    raise
                bar.update()
        return results

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return "SerialExecutor()"


class LocalExecutor(SerialExecutor):
    """Runs jobs in local worker processes (``concurrent.futures.ProcessPoolExecutor``).

    Args:
        workers: worker processes; default the cores this process may use. The pool is
            started at the first ``map`` and kept until :meth:`close`, so the workers'
            imports (torch, SB3, the compiled physics) are paid once.
        start_method: ``"spawn"`` (default: works everywhere, a clean interpreter per
            worker) or ``"forkserver"`` (POSIX; cheaper worker starts).
    """

    name = "local"

    def __init__(self, workers: int | None = None, start_method: str = "spawn"):
        self.workers = check_workers(workers)
        if start_method not in ("spawn", "forkserver"):
            raise ExecutorError(f"start_method must be 'spawn' or 'forkserver', "
                                f"got {start_method!r}")
        self.start_method = start_method
        self._pool: ProcessPoolExecutor | None = None

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            ctx = multiprocessing.get_context(self.start_method)
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                             initializer=stop_with_parent)
        return self._pool

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any], *, desc: str | None = None,
            progress: bool = True) -> list:
        jobs = list(jobs)
        if not jobs:
            return []
        pool = self._get_pool()
        index = {pool.submit(run_job, fn, job): i for i, job in enumerate(jobs)}
        results: list = [None] * len(jobs)
        pending = set(index)
        with _progress(len(jobs), desc, progress) as bar:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = index[fut]
                    exc = fut.exception()
                    if exc is not None:
                        for other in pending:
                            other.cancel()
                        raise _job_failed(i, jobs[i], exc)
                    results[i] = fut.result()
                    bar.update()
        return results

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __repr__(self) -> str:
        return f"LocalExecutor(workers={self.workers}, start_method={self.start_method!r})"


class RayExecutor(SerialExecutor):
    """Runs jobs as Ray tasks (one CPU each).

    Args:
        address: ``"local"`` starts a Ray instance on this machine (stopped again by
            :meth:`close`); anything else is passed to ``ray.init(address=...)`` to join a
            running cluster (``"auto"`` on a cluster node, ``"ray://HEAD:10001"`` from
            outside it). The cluster's nodes need this package installed (docs/ray.md).
        workers: for ``"local"``, the CPUs the local instance gets (default: the cores
            this process may use); for a cluster, ignored (the cluster's CPUs decide).
    """

    name = "ray"

    def __init__(self, address: str, workers: int | None = None):
        if not isinstance(address, str) or not address:
            raise ExecutorError(f"--ray needs 'local' or a cluster address, got {address!r}")
        try:
            import ray
        except ImportError as exc:
            raise ImportError(f"--ray needs Ray, which is not installed: {RAY_INSTALL}") \
                from exc
        self.address = address
        self._ray = ray
        self._started = False
        if address == "local":
            self.workers = check_workers(workers)
            if not ray.is_initialized():
                ray.init(num_cpus=self.workers, include_dashboard=False,
                         log_to_driver=False, configure_logging=False)
                self._started = True
        else:
            if not ray.is_initialized():
                ray.init(address=address, log_to_driver=False)
                self._started = True
            self.workers = int(ray.cluster_resources().get("CPU", 1))
        self._remote = ray.remote(num_cpus=1)(run_job)

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any], *, desc: str | None = None,
            progress: bool = True) -> list:
        ray = self._ray
        jobs = list(jobs)
        if not jobs:
            return []
        fn_ref = ray.put(fn)
        refs = [self._remote.remote(fn_ref, job) for job in jobs]
        index = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        with _progress(len(jobs), desc, progress) as bar:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    i = index[ref]
                    try:
                        ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:
                        for other in pending:
                            ray.cancel(other)
                        cause = exc.cause if exc.cause is not None else exc  # the job's own
                        raise _job_failed(i, jobs[i], cause) from None
                    bar.update()
        return ray.get(refs)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False

    def __repr__(self) -> str:
        return f"RayExecutor(address={self.address!r}, workers={self.workers})"


def check_workers(workers: int | None) -> int:
    """``workers`` as a positive int (None: :func:`available_cores`); an ExecutorError
    naming ``--workers`` otherwise."""
    if workers is None:
        return available_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ExecutorError(f"--workers must be a positive integer, got {workers!r}")
    return workers


def make_executor(ray: str | None = None, workers: int | None = None):
    """The executor for the command-line flags ``--ray ADDRESS`` and ``--workers N``.

    ``ray`` given: a :class:`RayExecutor` (``"local"`` or a cluster address). Otherwise
    ``workers == 1``: a :class:`SerialExecutor`; else a :class:`LocalExecutor` with
    ``workers`` processes (default: the cores this process may use).
    """
    if ray is not None:
        return RayExecutor(ray, workers)
    n = check_workers(workers)
    return SerialExecutor() if n == 1 else LocalExecutor(n)


def add_executor_flags(parser: argparse.ArgumentParser, jobs: str) -> None:
    """Add ``--workers N`` and ``--ray ADDRESS`` (read by :func:`make_executor`) to
    ``parser``; ``jobs`` says in the help which jobs they spread (e.g. "the grid points")."""
    from .cli_types import int_in

    parser.add_argument("--workers", type=int_in(1), default=None, metavar="N",
                        help=f"local worker processes for {jobs}, an integer >= 1; 1 runs them in this "
                             "process (default: one per core); with --ray local, the CPUs "
                             "of the local Ray instance")
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help=f"run {jobs} on Ray: 'local' starts a Ray instance on this "
                             "machine, an address ('auto', 'ray://HOST:10001') joins a "
                             f"running cluster; needs {RAY_INSTALL} (docs/ray.md) (default: "
                             "local worker processes, no Ray)")

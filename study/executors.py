"""Where independent jobs run: a pool of processes on this machine, or a Ray cluster beyond it.

Both executors take a picklable top-level function and a list of arguments, and yield each job's
index and result as the job finishes; a job's exception is raised in the caller. Neither decides
what the results mean: the caller (the simulation, the power analysis, the baselines) writes them.

- `ProcessExecutor`: ``workers`` processes on this machine, forked where that is safe (Linux, and the
  starting process runs no other thread: the workers begin with its imports instead of seconds of
  their own), spawned otherwise. A worker exits as soon as the process that started the pool is gone
  (even after kill -9), so no orphan goes on working.
- `RayExecutor`: the tasks of a Ray cluster (``ray.init(address)``; ``"local"`` starts a private
  one on this machine). The driver ships the code its jobs run (the packages it names, by default
  ``tips`` and ``study``, as Ray ``py_modules``), so every node runs the same code; the third-party
  packages must be installed on every node. Ray is an optional extra (``pip install -e .[ray]``). When the driver
  dies, Ray ends its tasks. `RayExecutor.remote` is True: a job may run on a machine that does not
  share this one's file system, so jobs there must not write files the caller relies on.
"""

from __future__ import annotations

import importlib.util
import os
import socket
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Protocol

from study.errors import UsageError
from study.worker_guard import exit_with_parent

EXECUTORS = ("process", "ray")
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MUJOCO_GL": "egl", "SDL_VIDEODRIVER": "dummy"}


class Executor(Protocol):
    """Runs jobs ``fn(*args)`` and yields ``(index, result)`` as each finishes."""

    name: str
    remote: bool  # jobs may run on another machine (no shared file system)
    workers: int  # how many jobs run at once (Ray: the cluster's CPUs when it started)

    def run(self, fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]],
            on_wait: Callable[[], None] | None = None) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(*jobs[index]))`` as each job finishes; ``on_wait`` is called about every
        half second while jobs run (for progress)."""
        ...

    def start(self) -> None:
        """Be ready to run jobs (the process pool: start its workers); `run` does it when not done."""
        ...

    def close(self) -> None: ...


def worker_start(parent: int) -> None:
    """A job process's start: exit as soon as ``parent`` is gone (even after kill -9; the watch starts
    before any heavy import, see `study.worker_guard`), then one torch thread."""
    exit_with_parent(parent)
    import torch

    torch.set_num_threads(1)


def start_method() -> str:
    """How `ProcessExecutor` starts its workers here: "fork" on Linux when this process runs no other
    thread, else "spawn". A fork copies only the calling thread, and a lock another thread held at
    that moment would stay locked in the child; on other systems fork is unsafe or missing."""
    return "fork" if sys.platform.startswith("linux") and threading.active_count() == 1 else "spawn"


class ProcessExecutor:
    """``workers`` processes on this machine (``method``: "fork" or "spawn"; default `start_method` when
    the pool starts). ``remote``: let the callers treat the jobs as if they ran elsewhere (what they do
    for Ray, here: the tests of that path run without Ray)."""

    name = "process"

    def __init__(self, workers: int, remote: bool = False, method: str | None = None) -> None:
        if method not in (None, "fork", "spawn"):
            raise ValueError(f"method={method!r}: expected 'fork', 'spawn' or None")
        self.workers = max(1, int(workers))
        self.remote = remote
        self._method = method
        self._pool: ProcessPoolExecutor | None = None

    def start(self) -> None:
        """Start the workers now rather than at the first `run`: before this process starts a thread
        (a progress display), so that they can be forked."""
        if self._pool is not None:
            return
        method = self._method or start_method()
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=get_context(method),
                                         initializer=worker_start, initargs=(os.getpid(),))
        if method == "fork":
            self._pool.submit(os.getpid).result()  # forks every worker now, while no other thread runs

    def run(self, fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]],
            on_wait: Callable[[], None] | None = None) -> Iterator[tuple[int, Any]]:
        if not jobs:
            return
        self.start()
        assert self._pool is not None
        pending = {self._pool.submit(fn, *args): i for i, args in enumerate(jobs)}
        try:
            while pending:
                done, _ = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                if on_wait is not None:
                    on_wait()
                for future in done:
                    index = pending.pop(future)
                    yield index, future.result()  # re-raises a job's error here
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def ray_available() -> str | None:
    """None when Ray can be imported, else why not (one sentence)."""
    try:
        import ray  # noqa: F401
    except ImportError as exc:
        return f"Ray is not installed ({exc}); install the extra: pip install -e .[ray]"
    return None


def package_dir(name: str) -> Path:
    """The folder of the top-level package ``name`` (found, not imported)."""
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise UsageError(f"--executor ray: cannot find the package {name!r} to send to the cluster")
    return Path(next(iter(spec.submodule_search_locations)))


class RayExecutor:
    """The tasks of a Ray cluster at ``address`` (``"local"``: a private cluster on this machine; None:
    ``RAY_ADDRESS`` or a private one). One CPU per job; ``packages``: the project's packages the jobs
    import, sent to every node."""

    name = "ray"
    remote = True

    def __init__(self, address: str | None = None, packages: Sequence[str] = ("tips", "study")) -> None:
        problem = ray_available()
        if problem:
            raise UsageError(f"--executor ray: {problem}")
        import ray

        from study.session import git_commit

        env = dict(THREAD_ENV)
        commit = git_commit()
        if commit:
            env["STUDY_GIT_COMMIT"] = commit  # the workers' copy of the code is not a git checkout
        runtime_env = {"py_modules": [str(package_dir(name)) for name in packages], "env_vars": env}
        target = None if address in (None, "local") else address
        if target is not None:
            _check_reachable(target)
        try:
            self._started_here = not ray.is_initialized()
            if self._started_here:
                ray.init(address=target, runtime_env=runtime_env, include_dashboard=False,
                         log_to_driver=False, configure_logging=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise UsageError(f"--executor ray: cannot connect to the Ray cluster at {address or 'RAY_ADDRESS'}: "
                             f"{exc}") from None
        self._ray = ray
        self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.address = address

    def run(self, fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]],
            on_wait: Callable[[], None] | None = None) -> Iterator[tuple[int, Any]]:
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        pending = {remote.remote(*args): i for i, args in enumerate(jobs)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
                if on_wait is not None:
                    on_wait()
                for ref in done:
                    index = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:
                        cause = getattr(exc, "cause", None)
                        raise (cause if isinstance(cause, BaseException) else exc) from None
                    yield index, result
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def start(self) -> None:
        """Nothing to start: the driver connected to the cluster when it was made."""

    def close(self) -> None:
        if self._started_here and self._ray.is_initialized():
            self._ray.shutdown()


def _check_reachable(address: str) -> None:
    """A ``host:port`` address must accept a connection within a few seconds (Ray itself retries for
    minutes); UsageError otherwise. Other forms (``auto``, ``ray://...``) are left to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or "/" in address:
        return
    try:
        with socket.create_connection((host, int(port)), timeout=5):
            pass
    except OSError as exc:
        raise UsageError(f"--executor ray: cannot connect to the Ray cluster at {address}: {exc.strerror or exc}; "
                         "start it with `ray start --head` there (see README, 'More than one machine')") from None


def make_executor(kind: str, workers: int, address: str | None = None,
                  packages: Sequence[str] = ("tips", "study")) -> Executor:
    """The executor named on the command line (``--executor process|ray [--address ADDR]``), started
    (a command makes it before it shows progress, whose display runs a thread); ``packages``: the
    project's packages its jobs import (sent to a Ray cluster)."""
    if kind == "process":
        if address is not None:
            raise UsageError("--address is for --executor ray; the process executor runs on this machine")
        executor = ProcessExecutor(workers)
        executor.start()
        return executor
    if kind == "ray":
        return RayExecutor(address, packages)
    raise UsageError(f"--executor {kind!r}: expected one of {', '.join(EXECUTORS)}")

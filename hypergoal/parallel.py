"""One function over many jobs in other processes — local worker processes or Ray tasks — with the results in job
order, so a command's output is the same whatever the number of workers (hypergoal-eval, hypergoal-collect).

    with ordered_map(run, jobs, initializer=prepare, initargs=(...), workers=4) as results:
        for result in results:
            ...

Each worker process calls ``initializer(*initargs)`` once and keeps what it made (a simulator, a policy) in its
module's globals, where ``run(job)`` finds it. Both are sent by reference, as module and name, so they must be
module-level functions of an importable module (a command started with ``python -m pkg.module`` is handled), and
``initargs`` should hold plain values (a Ray worker prepares again when they compare unequal to the last ones).
Ray is optional (the ``cluster`` extra) and imported only for ``ray_address`` (``with ray_connection(address):``
keeps one connection over several maps, as hypergoal-grid does); every node of the cluster needs
hypergoal installed and the files the jobs name (a bundle folder) at the same paths.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import importlib
import itertools
import logging
import multiprocessing as mp
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from hypergoal.errors import HypergoalError

#: how to install Ray, named in the error a missing install gives
CLUSTER_EXTRA = 'pip install "hypergoal[cluster]"'
#: ``ray_address`` that starts a Ray instance on this machine (Ray's own spelling)
LOCAL_RAY = "local"

_init_error: Exception | None = None  # a local worker's initializer failure, raised by each of its jobs
_ray_prepared: tuple | None = None  # (initializer, initargs) this Ray worker process last prepared with


class ClusterError(HypergoalError):
    """Ray is not installed or the cluster cannot be reached (exit code 1)."""


@contextlib.contextmanager
def ordered_map(run: Callable[[Any], Any], jobs: Iterable[Any], *, initializer: Callable[..., None],
                initargs: tuple = (), workers: int | None = None,
                ray_address: str | None = None) -> Iterator[Iterator[Any]]:
    """An iterator of ``run(job)`` for each job, in job order, computed ahead by ``workers`` spawned processes or,
    with ``ray_address``, as Ray tasks (``workers`` of them in flight; None: one per CPU of the cluster).

    Leaving the ``with`` block stops the work still running (after a ``break`` too). Ctrl-C is this process's: it
    raises KeyboardInterrupt in the block, local workers ignore it (so none prints a traceback), the workers are
    stopped (Ray tasks cancelled), and SIGINT stays ignored from then on.
    """
    run, initializer = _by_reference(run), _by_reference(initializer)
    if ray_address is None:
        results, stop = _local_map(run, jobs, initializer, initargs, workers or 1)
    else:
        results, stop = _ray_map(run, jobs, initializer, initargs, workers, ray_address)
    try:
        yield results
    except KeyboardInterrupt:
        # One Ctrl-C is enough: the process is on its way out, and further presses must not cut the workers'
        # shutdown short (nor the caller's, such as closing a file), so SIGINT stays ignored.
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        raise
    finally:
        with _sigint_ignored():
            stop()


@contextlib.contextmanager
def _sigint_ignored():
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _by_reference(fn: Callable) -> Callable:
    """``fn`` as imported from its module's real name: a ``python -m pkg.module`` process runs it as ``__main__``,
    which a spawned or Ray worker cannot import by that name (Ray would send a copy without the module's globals)."""
    if fn.__module__ != "__main__":
        return fn
    spec = getattr(sys.modules["__main__"], "__spec__", None)
    if spec is None:
        return fn
    return getattr(importlib.import_module(spec.name), fn.__qualname__)


# -- local worker processes -------------------------------------------------------------------------------------

def _local_map(run, jobs, initializer, initargs, workers: int) -> tuple[Iterator[Any], Callable[[], None]]:
    # spawn, not fork: MuJoCo's EGL context and onnxruntime's threads do not survive a fork
    pool = mp.get_context("spawn").Pool(workers, initializer=_init_local, initargs=(initializer, initargs))

    def stop() -> None:
        pool.terminate()
        pool.join()

    return pool.imap(functools.partial(_call_local, run), jobs), stop


def _init_local(initializer: Callable[..., None], initargs: tuple) -> None:
    """Pool initializer: Ctrl-C is the parent's to handle; a failure is kept and raised by every job, because a
    pool whose initializer raises starts new workers for ever and never returns a result."""
    global _init_error
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        initializer(*initargs)
    except Exception as err:  # noqa: BLE001 - re-raised in the parent by _call_local
        _init_error = err


def _call_local(run: Callable[[Any], Any], job: Any) -> Any:
    if _init_error is not None:
        raise _init_error
    return run(job)


# -- Ray ---------------------------------------------------------------------------------------------------------

def import_ray():
    """The ``ray`` module, or a :class:`ClusterError` that says how to install it."""
    try:
        import ray
    except ImportError:
        raise ClusterError(f"--ray needs Ray, which is not installed; install it with {CLUSTER_EXTRA}.") from None
    return ray


@contextlib.contextmanager
def ray_connection(address: str | None) -> Iterator[None]:
    """Ray connected to ``address`` (a Ray instance started here for ``LOCAL_RAY``) for the whole block, so that the
    ``ordered_map`` calls in it share one connection instead of each connecting again; nothing when None."""
    if address is None:
        yield
        return
    ray = import_ray()
    started = _connect_ray(ray, address)
    try:
        yield
    finally:
        if started:
            ray.shutdown()


def _connect_ray(ray, address: str) -> bool:
    """Connect to ``address`` unless connected already (a caller that set Ray up itself keeps it); whether it did."""
    if ray.is_initialized():
        return False
    options = {"include_dashboard": False} if address == LOCAL_RAY else {}
    try:
        ray.init(address=address, logging_level=logging.WARNING, **options)
    except (ConnectionError, ValueError, RuntimeError) as err:
        raise ClusterError(f"cannot start or reach a Ray cluster at {address!r} ({err}); give the head node's "
                           f"address (host:6379 or ray://host:10001) or {LOCAL_RAY!r}.") from None
    return True


def _ray_map(run, jobs, initializer, initargs, workers: int | None,
             address: str) -> tuple[Iterator[Any], Callable[[], None]]:
    ray = import_ray()
    started = _connect_ray(ray, address)
    in_flight = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    task = ray.remote(_call_ray)
    pending: collections.deque = collections.deque()

    def results() -> Iterator[Any]:
        todo = iter(jobs)
        pending.extend(task.remote(initializer, initargs, run, job) for job in itertools.islice(todo, in_flight))
        while pending:
            try:
                result = ray.get(pending[0])  # still pending, so cancelled if a Ctrl-C comes while waiting
            except ray.exceptions.RayTaskError as err:
                raise (err.cause if isinstance(err.cause, HypergoalError) else err) from None
            pending.popleft()
            pending.extend(task.remote(initializer, initargs, run, job) for job in itertools.islice(todo, 1))
            yield result

    def stop() -> None:
        for ref in pending:
            ray.cancel(ref, force=True)
        pending.clear()
        if started:
            ray.shutdown()

    return results(), stop


def _call_ray(initializer: Callable[..., None], initargs: tuple, run: Callable[[Any], Any], job: Any) -> Any:
    """One Ray task; the worker process is reused for later tasks, so it prepares only when the setup changes."""
    global _ray_prepared
    if _ray_prepared is None or _ray_prepared != (initializer, initargs):
        initializer(*initargs)
        _ray_prepared = (initializer, initargs)
    return run(job)

"""Execution backends behind one interface, for the one coordinator loop
(helix_cli.runner.coordinator.execute).

A `Connection` is opened once per invocation, before any row is written (so a Dask
scheduler that cannot be reached leaves nothing behind); `Connection.open(handle, workers)`
gives a `Backend`: one executor session, replaced when it breaks. A Backend
  submit(task) -> concurrent.futures.Future of a WorkerResult
  wait(futures, timeout) -> the done ones
  poll()          hands the workers' events to `handle(event)` (helix_cli.runner.worker)
  lost()          None, or why the backend broke as a whole (the in-flight runs are then
                  retried by the coordinator as new attempts)
  broke(exc)      whether a future's exception means that
  close(abort)    ends it; abort: cancel, terminate the workers, stop the Manager
  capacity        how many tasks it runs at once (the coordinator claims no more rows)
  nests           True when a task may start helper processes of its own (pool only: a
                  stability point alone then evaluates several omegas at once, using the
                  slots no queued run takes; a Dask worker's processes are daemonic)
  remote          True when a worker's start event names the host and pid that own a row
  grant_cell(n)   a shared integer (.value = n) the coordinator raises when it grants a
                  running stability point worker slots that freed up (pool only; else None)

Serial: the Task runs in this process at submit(); its events reach `handle` at once.
Pool:   a spawn-context ProcessPoolExecutor; events through a Manager queue.
Dask:   a dask.distributed Client executor; start/beat events as worker events on a topic,
        samples returned with the result.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import queue as _queue
import threading
import uuid
from multiprocessing.managers import SyncManager
from typing import Callable

from helix_cli.runner.model import stop_if_requested
from helix_cli.runner.processes import child_init, warm_up, worker_init
from helix_cli.runner.worker import CoordinatorFailed, Task, execute_task

Handle = Callable[[tuple], None]


class Backend:
    nests = False
    remote = False
    capacity = 1

    def submit(self, task: Task) -> cf.Future:
        raise NotImplementedError

    def wait(self, futures, timeout: float) -> set[cf.Future]:
        done, _ = cf.wait(list(futures), timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return done

    def poll(self) -> None:
        pass

    def lost(self) -> str | None:
        return None

    def grant_cell(self, slots: int):
        """None: this backend cannot grant a running task more slots."""
        return None

    def broke(self, exc: BaseException) -> bool:
        return False

    def close(self, abort: bool) -> None:
        pass


# ------------------------------------------------------------------------ serial
class _DirectChannel:
    """In-process channel: each event is handled at once (also from the heartbeat
    thread, hence the lock); a failure of the handler ends the run (CoordinatorFailed)."""

    def __init__(self, handle: Handle):
        self._handle, self._lock = handle, threading.Lock()

    def put(self, event: tuple) -> None:
        with self._lock:
            try:
                self._handle(event)
            except Exception as exc:  # noqa: BLE001 - e.g. the database refused a write
                raise CoordinatorFailed(exc) from exc
        stop_if_requested()     # a signal deferred while the handler wrote to the database


class SerialBackend(Backend):
    def __init__(self, handle: Handle):
        self._chan = _DirectChannel(handle)

    def submit(self, task: Task) -> cf.Future:
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(execute_task(task, self._chan))
        except CoordinatorFailed as exc:
            raise exc.error from None
        return fut


class SerialConnection:
    def open(self, handle: Handle, workers: int | None = None) -> Backend:
        return SerialBackend(handle)

    def close(self) -> None:
        pass


# -------------------------------------------------------------------------- pool
def abort_process_pool(ex: cf.ProcessPoolExecutor) -> None:
    """End a ProcessPoolExecutor now: cancel what has not started, SIGTERM its processes,
    SIGKILL those still alive after 5 s."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    end_processes(procs)


def end_processes(procs) -> None:
    """SIGTERM each live process, then wait for each (SIGKILL those alive after 5 s)."""
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=5)


def start_pool(workers: int, preload: tuple[str, ...] = ()) -> cf.ProcessPoolExecutor:
    """A spawn-context ProcessPoolExecutor of `workers` processes (worker_init), each given
    processes.warm_up(preload) at once: they spawn and import while the caller goes on."""
    ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                initializer=worker_init)
    for _ in range(workers):
        ex.submit(warm_up, tuple(preload))
    return ex


def start_manager() -> SyncManager:
    """The pool's Manager process (spawned, processes.child_init), started now."""
    manager = SyncManager(ctx=mp.get_context("spawn"))
    manager.start(child_init)
    return manager


def stop_manager(manager: SyncManager) -> None:
    """End the pool's Manager process: SIGTERM (SIGKILL after 5 s), then its own finalizer,
    which finds it gone. Called once the workers are ended (or never started), when the
    Manager's state (the event queue the coordinator has drained, the grant cells) is of no
    more use; its orderly shutdown, a spawned interpreter's teardown, took ~0.3 s of every
    `helix run --workers N` (session 10)."""
    proc = getattr(manager, "_process", None)
    if proc is not None:
        end_processes([proc])
    try:
        manager.shutdown()
    except Exception:  # noqa: BLE001 - a Manager that never started has nothing to shut down
        pass


class PoolBackend(Backend):
    def __init__(self, handle: Handle, workers: int,
                 executor: cf.ProcessPoolExecutor | None = None,
                 manager: SyncManager | None = None):
        """executor, manager: a start_pool of `workers` processes and a start_manager
        started earlier (PoolConnection), else started here (the workers import while the
        Manager starts)."""
        self._handle = handle
        self.capacity = workers
        self.nests = True        # its workers may start helper processes (OmegaPool)
        self.ex = executor if executor is not None else start_pool(workers)
        try:
            self.manager = manager if manager is not None else start_manager()
            self.chan = self.manager.Queue()
        except BaseException:
            abort_process_pool(self.ex)
            if manager is not None:
                stop_manager(manager)
            raise
        self._lost: str | None = None

    def submit(self, task: Task) -> cf.Future:
        return self.ex.submit(execute_task, task, self.chan)

    def grant_cell(self, slots: int):
        """A Manager integer: the worker slots a stability task may use now (the task reads
        it before every search step; runner/stability.py)."""
        return self.manager.Value("i", int(slots))

    def poll(self) -> None:
        while self._lost is None:
            try:
                event = self.chan.get_nowait()
            except _queue.Empty:
                return
            except (EOFError, OSError) as exc:
                self._lost = f"lost the Manager process of the worker pool ({exc!r})"
                return
            self._handle(event)

    def lost(self) -> str | None:
        proc = getattr(self.manager, "_process", None)
        if self._lost is None and proc is not None and not proc.is_alive():
            self._lost = (f"the Manager process (pid {proc.pid}) of the worker pool died "
                          f"(exit code {proc.exitcode})")
        return self._lost

    def broke(self, exc: BaseException) -> bool:
        return isinstance(exc, cf.process.BrokenProcessPool)

    def pids(self) -> list[int]:
        """The worker processes' pids (for tests and diagnostics)."""
        return [p.pid for p in (getattr(self.ex, "_processes", None) or {}).values()]

    def close(self, abort: bool) -> None:
        """End the workers and the Manager. Without `abort` every task has finished and the
        workers are idle: they are ended by SIGTERM all the same, as a spawned worker's
        own exit (the interpreter's teardown with numba loaded) took 0.4-1.0 s of every
        `helix run` (session 9); nothing of a run lives in an idle worker."""
        try:
            abort_process_pool(self.ex)
        finally:
            stop_manager(self.manager)


class PoolConnection:
    """Pool backends of `workers` processes. The first one's workers and Manager are
    started here (start_pool with `preload`, start_manager), when the connection is made
    before the run is planned: they spawn and import while the coordinator plans (~1.3 s of
    a `helix run` before its first task, session 9). What was not opened by then is ended
    by close()."""

    def __init__(self, workers: int, preload: tuple[str, ...] = ()):
        self.workers = workers
        self._ready: cf.ProcessPoolExecutor | None = None
        self._manager: cf.Future | None = None
        try:
            self._ready = start_pool(workers, preload)
            # the Manager starts in a thread (its spawn takes ~0.3 s): the planning goes on
            starter = cf.ThreadPoolExecutor(1, thread_name_prefix="helix-manager")
            self._manager = starter.submit(start_manager)
            starter.shutdown(wait=False)
        except BaseException:          # e.g. Ctrl-C while the processes spawn: none stays
            self.close()
            raise

    def _take_manager(self) -> SyncManager | None:
        """The Manager started with the connection (waiting for it), or None when it failed
        to start or was taken already."""
        fut, self._manager = self._manager, None
        if fut is None:
            return None
        try:
            return fut.result()
        except Exception:  # noqa: BLE001 - PoolBackend starts one itself (and then reports)
            return None

    def open(self, handle: Handle, workers: int | None = None) -> Backend:
        n = workers or self.workers
        ex, self._ready = self._ready, None
        manager = self._take_manager()
        if ex is not None and n != self.workers:        # a pool of one for a suspect run
            abort_process_pool(ex)
            ex = None
        return PoolBackend(handle, n, ex, manager)

    def close(self) -> None:
        ex, self._ready = self._ready, None
        if ex is not None:
            abort_process_pool(ex)
        manager = self._take_manager()
        if manager is not None:
            stop_manager(manager)


# -------------------------------------------------------------------------- dask
class _DaskChannel:
    """Worker side: events logged on a topic of the scheduler (msgpack-able tuples)."""

    def __init__(self, topic: str):
        self.topic = topic
        self._worker = None

    def __getstate__(self):
        return {"topic": self.topic}

    def __setstate__(self, state):
        self.topic, self._worker = state["topic"], None

    def put(self, event: tuple) -> None:
        if self._worker is None:   # first call is in the task's thread (the start event)
            from distributed import get_worker
            self._worker = get_worker()
        self._worker.log_event(self.topic, list(event))


class DaskBackend(Backend):
    remote = True

    def __init__(self, conn: "DaskConnection", handle: Handle):
        self.conn, self._handle = conn, handle
        self.ex = conn.client.get_executor(pure=False)
        self.chan = _DaskChannel(conn.topic)

    @property
    def capacity(self) -> int:
        try:
            return max(1, sum(self.conn.client.nthreads().values()))
        except Exception:  # noqa: BLE001 - the scheduler is gone: lost() says so
            return 1

    def submit(self, task: Task) -> cf.Future:
        task.stream = False
        return self.ex.submit(execute_task, task, self.chan)

    def poll(self) -> None:
        while True:
            try:
                event = self.conn.events.get_nowait()
            except _queue.Empty:
                return
            self._handle(tuple(event))

    def lost(self) -> str | None:
        status = getattr(self.conn.client, "status", "running")
        if status in ("closed", "closing", "failed"):
            return f"lost the connection to the dask scheduler {self.conn.address}"
        return None

    def close(self, abort: bool) -> None:
        try:
            self.ex.shutdown(wait=not abort)
        except Exception:  # noqa: BLE001 - the client may be gone already
            pass


class DaskConnection:
    def __init__(self, address: str, timeout: float = 30.0):
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise RuntimeError("--dask-scheduler needs the dask extra: "
                               "pip install -e '.[dask]'") from exc
        self.address = address
        try:
            self.client = Client(address, timeout=timeout)
        except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ...
            raise RuntimeError(f"cannot connect to the dask scheduler {address}: "
                               f"{exc}") from None
        self.topic = f"helix-{uuid.uuid4().hex}"
        self.events: _queue.Queue = _queue.Queue()
        self.client.subscribe_topic(self.topic, lambda ev: self.events.put(ev[1]))

    def open(self, handle: Handle, workers: int | None = None) -> Backend:
        return DaskBackend(self, handle)

    def close(self) -> None:
        try:
            self.client.unsubscribe_topic(self.topic)
        except Exception:  # noqa: BLE001
            pass
        self.client.close()


def connect(workers: int, dask_scheduler: str | None, dask_timeout: float = 30.0,
            preload: tuple[str, ...] = ()):
    """The Connection for the options: Dask (connects now), a process pool (its workers
    start now and import processes.warm_up's modules and `preload`), or serial."""
    if dask_scheduler:
        return DaskConnection(dask_scheduler, dask_timeout)
    if workers > 1:
        return PoolConnection(workers, preload)
    return SerialConnection()

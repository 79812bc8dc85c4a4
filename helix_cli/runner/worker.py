"""The worker side: one Task (a spec and the solver) run into a channel of events.

Whatever executes it (this process, a pool worker, a Dask worker), `execute_task` reports
to the coordinator through a channel with `put(event)`:
  ("start", run_id, host, pid)          the simulation begins in process pid on host
  ("data", run_id, rows, snaps)         a batch of sample / snapshot rows
  ("beat", run_id)                      still alive (every Task.heartbeat seconds)
  ("stab", run_id, rows)                stability_results rows of a stability run (one per
                                        evaluated omega, sent as each is computed)
Without a data channel (Dask: `Task.stream` False) the rows travel in the WorkerResult.
A Task with `stability` set (a runner.stability.StabilityJob) runs that analysis instead of
the solver.
Workers never touch the database.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Callable

from helix_cli.runner.model import Solver
from helix_cli.runner.processes import one_blas_thread
from helix_cli.scales import Scales
from helix_cli.simulation import SimulationResult, SimulationSpec
from helix_cli.store.rows import sample_row, snapshot_row


class ChannelLost(Exception):
    """The channel to the coordinator broke (its Manager or the coordinator is gone)."""


class CoordinatorFailed(BaseException):
    """Raised through the solver by an in-process channel when the coordinator could not
    handle an event (e.g. the database refused a write): ends the run, is not a failed
    point. `.error` is the original exception."""

    def __init__(self, error: BaseException):
        super().__init__(str(error))
        self.error = error


@dataclass
class Task:
    run_id: int
    spec: SimulationSpec
    solver: Solver
    scales: Scales
    batch: int
    seconds: float
    heartbeat: float
    stream: bool = True        # data events through the channel (else in the result)
    stability: object | None = None   # runner.stability.StabilityJob of a stability run


@dataclass
class WorkerResult:
    run_id: int
    status: str                # completed | failed | interrupted
    result: SimulationResult | None = None
    message: str | None = None
    wall_seconds: float = 0.0
    worker: str = ""
    rows: list = field(default_factory=list)
    snaps: list = field(default_factory=list)
    stab_rows: list = field(default_factory=list)
    stability: dict | None = None     # runner.stability.run_stability's result


class BatchingSink:
    """A SimulationSink that buffers sample rows; `emit(rows, snaps)` is called every
    `batch` samples or `seconds` seconds, and on `flush()`."""

    def __init__(self, scales: Scales, emit: Callable[[list, list], None], batch: int,
                 seconds: float):
        self.scales, self._emit, self.batch, self.seconds = scales, emit, batch, seconds
        self._rows: list[dict] = []
        self._snaps: list[dict] = []
        self._last = time.monotonic()
        self.n_samples = 0

    def sample(self, sample) -> None:
        self._rows.append(sample_row(sample, self.scales))
        self.n_samples += 1
        if len(self._rows) >= self.batch or time.monotonic() - self._last >= self.seconds:
            self.flush()

    def snapshot(self, snap) -> None:
        self._snaps.append(snapshot_row(snap, self.scales))
        if time.monotonic() - self._last >= self.seconds:
            self.flush()

    def should_stop(self) -> bool:
        return False

    def flush(self) -> None:
        if self._rows or self._snaps:
            rows, snaps = self._rows, self._snaps
            self._rows, self._snaps = [], []
            self._emit(rows, snaps)
        self._last = time.monotonic()


class _Beat:
    """A daemon thread that puts ("beat", run_id) every `every` seconds until stopped."""

    def __init__(self, put: Callable[[tuple], None], run_id: int, every: float):
        self._stop = threading.Event()
        self._put, self._rid, self._every = put, run_id, every
        self._t = threading.Thread(target=self._loop, daemon=True, name="helix-heartbeat")
        self._t.start()

    def _loop(self) -> None:
        while not self._stop.wait(self._every):
            try:
                self._put(("beat", self._rid))
            except BaseException:  # noqa: BLE001 - the main loop reports a lost channel
                return

    def stop(self) -> None:
        self._stop.set()


def describe(exc: BaseException) -> str:
    tb = traceback.format_exception(type(exc), exc, exc.__traceback__)
    return f"{type(exc).__name__}: {exc}\n" + "".join(tb[-3:])


def execute_task(task: Task, channel) -> WorkerResult:
    """Run one simulation; report through `channel.put` (see the module docstring).
    A solver exception is a failed run; a broken channel an interrupted one. A
    KeyboardInterrupt (or any BaseException) flushes what was computed and propagates."""

    from helix_cli.runner.planning import hostname
    host, pid = hostname(), os.getpid()
    out = WorkerResult(task.run_id, "failed", worker=f"{host}:{pid}")

    def put(event: tuple) -> None:
        try:
            channel.put(event)
        except (OSError, EOFError) as exc:   # BrokenPipe, ConnectionRefused, ...
            raise ChannelLost(f"lost the channel to the coordinator: {exc!r}") from exc

    def emit(rows, snaps):
        if task.stream:
            put(("data", task.run_id, rows, snaps))
        else:
            out.rows.extend(rows)
            out.snaps.extend(snaps)

    def emit_stab(row):
        if task.stream:
            put(("stab", task.run_id, [row]))
        else:
            out.stab_rows.append(row)

    sink = BatchingSink(task.scales, emit, task.batch, task.seconds)
    t0 = time.perf_counter()
    beat = None
    try:
        put(("start", task.run_id, host, pid))
        beat = _Beat(put, task.run_id, task.heartbeat)
        with one_blas_thread():
            if task.stability is not None:
                from helix_cli.runner.stability import run_stability
                out.stability = run_stability(task.stability, task.scales, emit_stab)
                res = None
            else:
                res = task.solver(task.spec, sink)
        sink.flush()
        out.result = res
        out.status = ("interrupted" if res is not None and res.stopped == "interrupted"
                      else "completed")
    except ChannelLost as exc:
        out.status, out.message = "interrupted", str(exc)
    except Exception as exc:  # a failed point is recorded and does not stop the others
        try:
            sink.flush()
        except ChannelLost as lost:
            out.status, out.message = "interrupted", str(lost)
        else:
            out.message = describe(exc)
    except BaseException as stop:   # Ctrl-C, SIGTERM, or the in-process coordinator failed
        if not isinstance(stop, CoordinatorFailed):
            try:
                sink.flush()
            except BaseException:  # noqa: BLE001 - keep the original reason
                pass
        raise
    finally:
        if beat is not None:
            beat.stop()
    out.wall_seconds = time.perf_counter() - t0
    return out

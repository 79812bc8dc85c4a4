"""The runner's records: options, the plan of one run, outcomes and the report."""

from __future__ import annotations

import signal
import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

from helix_cli.simulation import SimulationResult, SimulationSink, SimulationSpec

# The signals (SIGINT or SIGTERM) that asked this coordinator to stop, recorded by the
# handler of runner/api.py. The handler raises at once unless the main thread is inside
# database-driver code (see in_database_code); then the stop is deferred to the next
# stop_if_requested() (the dispatch loop calls it every WAIT_S, the in-process channel after
# each event), so a connection is never left mid-statement, e.g. psycopg in pipeline mode.
STOP_REQUESTED: list[int] = []

_DRIVER_MODULES = ("sqlalchemy", "psycopg", "sqlite3", "alembic")


class Terminated(BaseException):
    """Raised in the main thread for SIGTERM (runner/api.py)."""

    def __init__(self, signum: int):
        super().__init__(f"signal {signum}")
        self.signum = signum


def stop_exception(signum: int) -> BaseException:
    """KeyboardInterrupt for SIGINT, Terminated(signum) otherwise."""
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def in_database_code(frame) -> bool:
    """True when `frame` or one of its callers runs in a database driver's module."""
    while frame is not None:
        name = frame.f_globals.get("__name__", "")
        if name.split(".", 1)[0] in _DRIVER_MODULES:
            return True
        frame = frame.f_back
    return False


def stop_if_requested() -> None:
    """In the main thread, raise the stop a signal asked for (STOP_REQUESTED) and the
    handler deferred; elsewhere, or with no request, do nothing."""
    if STOP_REQUESTED and threading.current_thread() is threading.main_thread():
        raise stop_exception(STOP_REQUESTED[-1])


if TYPE_CHECKING:   # not imported at run time: a worker process needs none of them
    from helix_cli.protocols.build import RunPlan
    from helix_cli.store.models import Run

# The physics entry point: simulate(spec, sink) -> SimulationResult
# (helix_cli.driver.simulate, or a fake in tests). A pool or Dask worker receives it
# pickled in its Task, so it must be a module-level function.
Solver = Callable[[SimulationSpec, SimulationSink], SimulationResult]


def default_solver(spec: SimulationSpec, sink: SimulationSink) -> SimulationResult:
    """helix_cli.driver.simulate, imported where the run executes (this process when serial,
    else the pool or Dask worker that unpickles the Task): the coordinator of a pool run then
    never loads the physics and its compiled kernels (numba, llvmlite: ~0.8 s of its start-up
    and ~0.4 s of its exit, session 9)."""
    from helix_cli.driver import simulate
    return simulate(spec, sink)

SAMPLE_BATCH = 200          # commit samples every this many ...
COMMIT_SECONDS = 2.0        # ... or this many seconds, whichever first
HEARTBEAT_SECONDS = 30.0    # a running row's heartbeat_at is renewed this often
STALE_HEARTBEAT_S = 300.0   # a `running` row without a heartbeat for this long is stale


@dataclass
class RunOptions:
    workers: int = 1
    retry_failed: bool = False
    force: bool = False
    discard_old: bool = False
    dask_scheduler: str | None = None
    dry_run: bool = False
    sample_batch: int = SAMPLE_BATCH
    commit_seconds: float = COMMIT_SECONDS
    heartbeat_seconds: float = HEARTBEAT_SECONDS
    dask_timeout: float = 30.0          # [s] to connect to the scheduler


@dataclass
class PlannedRun:
    plan: RunPlan
    action: str            # run | resume | retry | force | supersede | skip-completed | skip-failed | skip-running
    note: str = ""
    old: Run | None = None
    run_id: int | None = None

    @property
    def todo(self) -> bool:
        return not self.action.startswith("skip")


@dataclass
class RunOutcome:
    run_id: int
    label: str
    status: str
    message: str | None = None
    wall_seconds: float | None = None
    t_end: float | None = None         # simulated time reached [s]


@dataclass
class RunReport:
    experiment_id: int | None
    planned: list[PlannedRun]
    outcomes: list[RunOutcome] = field(default_factory=list)
    interrupted_by_user: bool = False
    signal: int | None = None          # SIGINT / SIGTERM that stopped the invocation
    stale_marked: list[int] = field(default_factory=list)
    adaptive_notes: dict[int, str] = field(default_factory=dict)   # point index -> last note

    def count(self, status: str) -> int:
        return sum(o.status == status for o in self.outcomes)

    @property
    def held_elsewhere(self) -> list[PlannedRun]:
        """Runs skipped because another live helix process holds them."""
        return [p for p in self.planned if p.action == "skip-running"]

    @property
    def all_completed(self) -> bool:
        """Every run this invocation was responsible for completed (a run another live
        process holds is that process's responsibility)."""
        done = {o.run_id: o.status for o in self.outcomes}
        for p in self.planned:
            if p.action in ("skip-completed", "skip-running"):
                continue
            if p.run_id is None or done.get(p.run_id) != "completed":
                return False
        return not self.interrupted_by_user

    @property
    def exit_code(self) -> int:
        if self.interrupted_by_user:
            return 128 + (self.signal or 2)    # 130 SIGINT, 143 SIGTERM
        return 0 if self.all_completed else 1

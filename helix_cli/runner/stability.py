"""The worker side of a `protocol.kind: stability` run: omega_b of one point by the stability of
its periodic orbit (helix_cli.stability.spec.point_omega_b), each evaluated omega reported as
soon as it is computed.

A stability point is ONE run row (config/resolved.py ResolvedPoint.runs), planned, claimed,
heart-beaten, interrupted and resumed exactly like a simulation run (runner/coordinator.py).
Its "samples" are `stability_results` rows, one per evaluated omega, sent to the coordinator
as ("stab", run_id, [row]) events (store/repository.py stability_row) right after each omega;
the result (omega_b, half the final bracket) goes to run_results and group_results
(analysis/stability.py). A new attempt of an interrupted (or failed) run takes over the rows of
the earlier attempts (Repository.reuse_stability_results) and passes them as `known`, so the
deterministic Brent search asks for the same omegas and computes none of them twice.

`analyse(point, on_point=None, known=None)` is the analysis a StabilityJob runs (a module-level
function, pickled into pool and Dask workers; tests pass a fake one). `point_omega_b` here is
the default: helix_cli.stability.spec.point_omega_b.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable


@dataclass
class StabilityJob:
    """What a worker needs for a stability run: the resolved point (ResolvedPoint), the
    evaluated omegas taken over from earlier attempts (store.records.StabilityEvaluation,
    any object with .omega [rad/s] and .growth_rate [1/s]) and the analysis."""

    point: object
    known: tuple = ()
    analyse: Callable | None = None
    kwargs: dict = field(default_factory=dict)
    parallel: int = 1                  # omegas per search step (OmegaPool below when > 1)
    slots: object | None = None        # shared .value: the slots granted now (>= parallel)
    capacity: int = 1                  # at most that many omegas per step (the pool's size)


def point_omega_b(point, on_point=None, known=None, **kwargs):
    """helix_cli.stability.spec.point_omega_b(point, on_point=..., known=..., **kwargs) ->
    StabilityResult (imported here so that pool and Dask workers import the analysis only
    when they run a stability point)."""
    from helix_cli.stability import spec as sspec
    return sspec.point_omega_b(point, on_point=on_point, known=known, **kwargs)


@dataclass(frozen=True)
class KnownPoint:
    """An evaluated omega taken over from an earlier attempt, as the search's `known` gets it:
    omega [rad/s], growth_rate sigma [1/s], the multipliers (complex, by modulus) and
    `evaluations` as a dict like a StabilityPoint's (search.CriticalSearch.evaluations sums
    it). It carries no orbit state: a search must not warm-start from it."""

    omega: float
    growth_rate: float
    multipliers: tuple = ()
    evaluations: dict = field(default_factory=dict)

    @classmethod
    def of(cls, rec) -> "KnownPoint":
        n = getattr(rec, "evaluations", None)
        return cls(float(rec.omega), float(rec.growth_rate),
                   tuple(getattr(rec, "multipliers", ()) or ()),
                   {"stored": int(n)} if isinstance(n, int) else dict(n or {}))


START_METHOD = "fork" if sys.platform.startswith("linux") else "spawn"   # OmegaPool's helpers


class OmegaPool:
    """The helper processes of one stability run that evaluates several omegas per search
    step (search.critical_omega's executor): up to `workers` processes with the pool
    workers' initializer (one BLAS thread, Ctrl-C ignored, exit when this process is gone:
    processes.watch_parent), started when a step first needs them (a point granted slots
    only later starts them then) and ended on exit; on an exception (a failed point, Ctrl-C,
    SIGTERM turned into an exception) they are terminated at once rather than waited for.
    workers 0: no processes, `executor` None. On Linux the helpers are forked from this
    worker (`START_METHOD`): its modules and compiled kernels are loaded already, so a
    helper computes within ~0.1 s instead of after ~2.5 s of imports (ProcessPoolExecutor
    forks all of them at the first submit, before its own thread starts); elsewhere spawned."""

    def __init__(self, workers: int):
        self.workers = max(0, int(workers))
        self.executor = None

    def __enter__(self) -> "OmegaPool":
        if self.workers > 0:
            import concurrent.futures as cf
            import multiprocessing as mp

            from helix_cli.runner.processes import worker_init
            self.executor = cf.ProcessPoolExecutor(self.workers, mp.get_context(START_METHOD),
                                                   initializer=worker_init)
        return self

    def __exit__(self, kind, exc, tb) -> None:
        ex, self.executor = self.executor, None
        if ex is None:
            return
        if kind is None:
            ex.shutdown(wait=True)
        else:
            from helix_cli.runner.backends import abort_process_pool
            abort_process_pool(ex)


def granted_width(job: StabilityJob, most: int):
    """The search's `parallel`: job.parallel, or with a shared `slots` cell a callable that
    reads the slots granted now (between 1 and `most`; the last value read when the cell
    cannot be read, e.g. the coordinator's Manager is gone)."""
    if job.slots is None:
        return job.parallel
    last = [max(1, min(most, job.parallel))]

    def width() -> int:
        try:
            last[0] = max(1, min(most, int(job.slots.value)))
        except Exception:  # noqa: BLE001 - a Manager that is gone: keep what was granted
            pass
        return last[0]
    return width


def run_stability(job: StabilityJob, scales, emit: Callable[[dict], None]) -> dict:
    """Run the job's analysis; emit(row) (a stability_results row, store/rows.py
    stability_row) after each newly evaluated omega, with its wall time: the point's own
    `seconds` (floquet.analyse's, measured in the process that computed it, so the second
    omega of a batch computed by a helper gets its own time), else the time since the
    previous row. Returns the result:
    omega_b, omega_b_err [rad/s] (half the final bracket), omega_bar_b, omega_bar_b_err,
    bracket [lo, hi] [rad/s], n_omega (omegas the search used), n_new (computed here),
    n_nodes."""
    from helix_cli.store.rows import stability_row
    analyse = job.analyse or point_omega_b
    n_nodes = getattr(job.point, "n_nodes", None)
    state = {"t": time.perf_counter(), "new": 0}

    def on_point(pt) -> None:
        now = time.perf_counter()
        own = getattr(pt, "seconds", None)          # timed where it ran (worker or helper)
        took = float(own) if own is not None and math.isfinite(own) else now - state["t"]
        row = stability_row(pt, scales, wall_seconds=took, n_nodes=n_nodes)
        state["t"], state["new"] = now, state["new"] + 1
        emit(row)

    known = {float(k.omega): KnownPoint.of(k) for k in job.known}
    most = max(job.parallel, job.capacity) if job.slots is not None else job.parallel
    with OmegaPool(most - 1) as pool:            # helper processes start when first used
        extra = {} if pool.executor is None else {"executor": pool.executor,
                                                  "parallel": granted_width(job, most)}
        res = analyse(job.point, on_point=on_point, known=known, **job.kwargs, **extra)
    search = res.search
    return {"omega_b": float(res.omega_b), "omega_b_err": float(res.omega_b_err),
            "omega_bar_b": float(res.omega_bar_b), "omega_bar_b_err": float(res.omega_bar_b_err),
            "bracket": [float(search.lo), float(search.hi)],
            "n_omega": len({q.omega for q in search.points}), "n_new": state["new"],
            "n_nodes": n_nodes}

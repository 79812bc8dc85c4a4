"""The coordinator: the one process that writes the database, and the one dispatch loop
every backend runs through (helix_cli.runner.backends).

`execute` claims a planned run (pending -> running, atomically) only when the backend has
room for it, submits its Task, hands the workers' events to `Coordinator.handle`, and
records each result. When a backend breaks as a whole (a pool worker died, the Manager is
gone), the runs in flight with it become `interrupted` (archived, with what they had
committed) and are retried as new attempts, those that had started one at a time (pool of
one), so only a run that kills its worker on its own is recorded `failed`.
"""

from __future__ import annotations

import os
import time
from typing import Callable

from helix_cli.analysis.run_summary import summarize
from helix_cli.analysis.stability import stability_run_summary
from helix_cli.runner.model import (PlannedRun, RunOptions, RunOutcome, Solver,
                                    stop_if_requested)
from helix_cli.runner.planning import hostname
from helix_cli.runner.worker import Task, WorkerResult, describe
from helix_cli.store.repository import Repository

MAX_POOL_RESTARTS = 3
WAIT_S = 0.2


class Coordinator:
    def __init__(self, repo: Repository, opts: RunOptions, experiment_id: int, log,
                 progress: Callable[[RunOutcome], None] | None = None,
                 on_data: Callable[[int, str, float, float], None] | None = None,
                 stability: Callable | None = None):
        self.repo, self.opts, self.experiment_id = repo, opts, experiment_id
        # the analysis of stability runs (runner.stability; None = point_omega_b)
        self.stability = stability
        self.log, self.progress, self.on_data = log, progress, on_data
        self.host, self.pid = hostname(), os.getpid()
        self.runs: dict[int, PlannedRun] = {}     # run id -> its plan
        self.running: set[int] = set()            # rows this process holds (claimed)
        self.started: set[int] = set()            # ... whose simulation has begun
        self.remote = False                       # the current backend's workers own rows
        self.outcomes: list[RunOutcome] = []
        self._beat_at = time.monotonic()

    def label(self, run_id: int) -> str:
        p = self.runs.get(run_id)
        return p.plan.label() if p is not None else ""

    # ------------------------------------------------------------------ row states
    def claim(self, p: PlannedRun) -> bool:
        """pending -> running for this process; False when another process was faster."""
        if not self.repo.claim_run(p.run_id, self.host, self.pid, None):
            p.action = "skip-running"
            p.note = f"run {p.run_id} was claimed by another helix process"
            self.log(f"run {p.run_id} [{p.plan.label()}]: claimed by another helix process; "
                     "skipped")
            return False
        self.runs[p.run_id] = p
        self.running.add(p.run_id)
        return True

    def handle(self, event: tuple) -> None:
        """An event of a worker (helix_cli.runner.worker)."""
        kind, rid = event[0], event[1]
        if rid not in self.running:
            return                      # a late event of a run no longer held
        if kind == "start":
            host, pid = event[2], int(event[3])
            self.repo.worker_started(rid, f"{host}:{pid}", *((host, pid) if self.remote
                                                              else ()))
            self.started.add(rid)
        elif kind == "data":
            self.data(rid, event[2], event[3])
        elif kind == "stab":
            self.repo.add_stability_results(rid, event[2])
        elif kind == "beat":
            self.repo.heartbeat([rid])

    def data(self, run_id: int, rows, snaps) -> None:
        self.repo.add_samples(run_id, rows)
        self.repo.add_snapshots(run_id, snaps)
        if self.on_data and rows:
            p = self.runs[run_id]
            self.on_data(run_id, p.plan.label(), rows[-1]["t"], p.plan.duration)

    def beat_waiting(self) -> None:
        """Heartbeat of claimed rows whose simulation has not begun yet (queued)."""
        now = time.monotonic()
        if now - self._beat_at >= self.opts.heartbeat_seconds:
            self._beat_at = now
            self.repo.heartbeat(sorted(self.running - self.started))

    def finish(self, wr: WorkerResult) -> RunOutcome:
        res = wr.result
        fields = {"wall_seconds": wr.wall_seconds, "message": wr.message}
        if res is not None:
            fields.update(n_steps=res.n_steps, t_end=res.t_end, h0=res.h0,
                          stopped=res.stopped, n_nodes=res.n_nodes, dt=res.dt)
        stab = wr.stability
        if stab is not None and stab.get("n_nodes") is not None:
            fields.update(n_nodes=int(stab["n_nodes"]))
        if wr.status == "interrupted" and not wr.message:
            fields["message"] = "the solver stopped on request"
        self.repo.finish_run(wr.run_id, wr.status, **fields)
        self.running.discard(wr.run_id)
        self.started.discard(wr.run_id)
        if wr.status == "completed" and stab is not None:
            plan = self.runs[wr.run_id].plan
            self.repo.save_result(wr.run_id, stability_run_summary(
                stab, plan.buckling_threshold, plan.steady_fraction))
        elif wr.status == "completed":
            self._summarize(wr.run_id, res.stopped if res is not None else None)
        o = RunOutcome(wr.run_id, self.label(wr.run_id), wr.status, wr.message,
                       wr.wall_seconds, None if res is None else res.t_end)
        self.outcomes.append(o)
        msg = f"run {wr.run_id} [{o.label}] {wr.status} in {wr.wall_seconds:.1f} s"
        if res is not None:
            p = self.runs.get(wr.run_id)
            msg += f", simulated t = {res.t_end:.4g} s"
            if p is not None:
                msg += f" of {p.plan.duration:.4g} s"
        if stab is not None:
            msg += (f": omega_bar_b = {stab['omega_bar_b']:.6g} +- {stab['omega_bar_b_err']:.2g}"
                    f" ({stab['n_omega']} omegas, {stab['n_new']} computed now)")
        if wr.message and wr.status != "completed":
            msg += ": " + wr.message.splitlines()[0]
        self.log(msg)
        if self.progress:
            self.progress(o)
        return o

    def _summarize(self, run_id: int, stopped: str | None = None) -> None:
        plan = self.runs[run_id].plan
        summary = summarize(self.repo.sample_arrays(run_id),
                            threshold=plan.buckling_threshold,
                            steady_fraction=plan.steady_fraction,
                            ramp=plan.protocol_kind == "ramp", stopped=stopped)
        self.repo.save_result(run_id, summary)

    def interrupt_all(self, why: str) -> list[int]:
        """Mark every row this process holds `interrupted` (counted as outcomes)."""
        ids = sorted(self.running)
        self.repo.mark_interrupted(ids, why)
        for rid in ids:
            self.outcomes.append(RunOutcome(rid, self.label(rid), "interrupted", why))
        self.running.clear()
        self.started.clear()
        return ids

    def requeue(self, p: PlannedRun, why: str) -> bool:
        """A run whose backend broke under it: its row becomes interrupted and archived
        (with what it had committed), and a new `pending` attempt takes its place.
        False when another process took the run over meanwhile."""
        old = p.run_id
        self.repo.mark_interrupted([old], why)
        self.running.discard(old)
        self.started.discard(old)
        pl = p.plan
        rid = self.repo.create_pending_run(self.experiment_id, pl.run_key, pl.params,
                                           pl.coords, pl.columns, pl.point_index,
                                           pl.sub_index, replaces=(old, "interrupted"))
        self.outcomes.append(RunOutcome(old, pl.label(), "interrupted", why))
        if rid is None:
            p.action, p.note = "skip-running", f"run {old} was taken over by another process"
            self.log(f"run {old} [{pl.label()}]: {why}; another helix process took it over")
            return False
        p.run_id = rid
        self.runs[rid] = p
        self.log(f"run {old} [{pl.label()}]: {why}; retrying it as run {rid}")
        return True

    def task(self, p: PlannedRun, solver: Solver, spare: int = 1, cell=None,
             capacity: int = 1) -> Task:
        """The Task of run p; spare: the backend's worker slots p may use (a stability point
        then evaluates that many omegas per search step, runner/stability.py OmegaPool);
        cell: the backend's grant_cell, through which slots that free up later are granted
        (up to `capacity` omegas per step), or None."""
        job = None
        if p.plan.protocol_kind == "stability":
            from helix_cli.runner.stability import StabilityJob
            known = self.repo.reuse_stability_results(p.run_id)
            if known:
                self.log(f"run {p.run_id} [{p.plan.label()}]: {len(known)} evaluated omega(s) "
                         "taken over from earlier attempts (not computed again)")
            job = StabilityJob(p.plan.point, tuple(known), self.stability,
                               parallel=max(1, int(spare)), slots=cell,
                               capacity=max(1, int(capacity)))
        return Task(p.run_id, p.plan.spec, solver, p.plan.scales, self.opts.sample_batch,
                    self.opts.commit_seconds, self.opts.heartbeat_seconds, stability=job)


def _grant_free_slots(coord: Coordinator, backend, inflight: dict, slots: dict,
                      cells: dict) -> None:
    """Nothing is left to claim: the worker slots that freed up go to the running stability
    point started last (its search then evaluates that many more omegas per step)."""
    free = backend.capacity - sum(slots.values())
    if free <= 0 or not cells:
        return
    fut = list(cells)[-1]
    try:
        cells[fut].value = slots[fut] + free
    except Exception:  # noqa: BLE001 - a Manager that broke: the pool's loss is handled
        return
    slots[fut] += free
    p = inflight[fut]
    coord.log(f"run {p.run_id} [{p.plan.label()}]: {free} freed worker slot(s) granted "
              f"(now {slots[fut]} omegas per search step)")


def execute(coord: Coordinator, conn, todo: list[PlannedRun], solver: Solver) -> None:
    """Run the planned runs (with `pending` rows) through backends opened from `conn`
    (helix_cli.runner.backends); see the module docstring."""
    queue = list(todo)
    suspects: set[int] = set()          # run ids to retry alone
    restarts = 0
    while queue:
        alone = next((p for p in queue if p.run_id in suspects), None)
        batch = [alone] if alone is not None else list(queue)
        backend = conn.open(coord.handle, 1 if alone is not None else None)
        coord.remote = backend.remote
        inflight: dict = {}
        slots: dict = {}                # future -> worker slots its task uses
        cells: dict = {}                # future -> grant cell of a running stability task
        unsent: list[PlannedRun] = []   # claimed, but the pool broke before it took them
        broken: str | None = None
        try:
            while batch or inflight:
                while batch and len(inflight) < backend.capacity:
                    p = batch.pop(0)
                    queue.remove(p)
                    if coord.claim(p):
                        # a stability point may use the slots no queued run will take
                        nests = getattr(backend, "nests", False)
                        spare = (backend.capacity - sum(slots.values()) - len(batch)
                                 if nests else 1)
                        try:
                            cell = (backend.grant_cell(max(1, spare)) if nests and
                                    p.plan.protocol_kind == "stability" else None)
                            task = coord.task(p, solver, spare, cell, backend.capacity)
                            fut = backend.submit(task)
                            inflight[fut] = p
                            slots[fut] = task.stability.parallel if task.stability else 1
                            if cell is not None:
                                cells[fut] = cell
                        except Exception as exc:  # noqa: BLE001 - a pool that broke meanwhile
                            if not backend.broke(exc):
                                raise
                            broken = "its worker pool broke (a worker process died)"
                            unsent.append(p)
                            break
                if broken:              # keep what finished before the pool broke
                    done = {fut for fut in inflight if fut.done()}
                else:
                    done = backend.wait(inflight, WAIT_S) if inflight else set()
                    stop_if_requested()
                    backend.poll()
                    broken = backend.lost()
                    if broken:
                        break
                for fut in done:
                    p = inflight[fut]
                    try:
                        wr = fut.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker, unpicklable
                        if backend.broke(exc):
                            broken = "its worker pool broke (a worker process died)"
                            continue
                        wr = WorkerResult(p.run_id, "failed", message=describe(exc))
                    del inflight[fut]
                    slots.pop(fut, None)
                    cells.pop(fut, None)
                    if wr.rows or wr.snaps:
                        coord.data(p.run_id, wr.rows, wr.snaps)
                    if wr.stab_rows:
                        coord.repo.add_stability_results(p.run_id, wr.stab_rows)
                    coord.finish(wr)
                if broken:
                    break
                if done and not batch:
                    _grant_free_slots(coord, backend, inflight, slots, cells)
                coord.beat_waiting()
        finally:
            backend.close(abort=broken is not None or bool(inflight))
        if broken is None:
            continue
        restarts += 1
        victims = list(inflight.values()) + unsent
        if alone is not None and alone in victims:
            coord.finish(WorkerResult(alone.run_id, "failed", message=(
                "worker process died (killed or crashed) while running it, also when "
                "run alone")))
            continue
        for p in victims:
            began = p.run_id in coord.started
            if coord.requeue(p, broken):
                queue.append(p)
                if began:
                    suspects.add(p.run_id)
        if restarts > MAX_POOL_RESTARTS + len(todo):
            for p in queue:
                if coord.claim(p):
                    coord.finish(WorkerResult(p.run_id, "failed",
                                              message="worker pool kept breaking"))
            queue.clear()

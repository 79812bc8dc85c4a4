"""run_experiment: plan, claim and run every point of an experiment, round after round.

Signals: SIGINT (Ctrl-C) and SIGTERM (kill, SLURM) stop the invocation: the rows this
process holds become `interrupted`, the backend's processes are ended, and the report's
exit code is 130 / 143. A database that refuses writes (disk full, read-only, connection
lost) ends the invocation with a RunnerError (one message); the held rows are marked
`interrupted` if the database still takes that, else the next `helix run` marks them stale.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Callable

from sqlalchemy.exc import SQLAlchemyError

from helix_cli import __version__
from helix_cli.analysis.groups import refresh_groups_after_run
from helix_cli.config.resolved import ResolvedExperiment
from helix_cli.protocols.build import build_experiment
from helix_cli.runner.adaptive import AdaptiveRounds
from helix_cli.runner.backends import connect
from helix_cli.runner.coordinator import Coordinator, execute
from helix_cli.runner.model import (STOP_REQUESTED, PlannedRun, RunOptions, RunOutcome,
                                    RunReport, Solver, Terminated, default_solver,
                                    in_database_code, stop_exception, stop_if_requested)
from helix_cli.runner.planning import git_commit, mark_stale, materialize, plan_runs
from helix_cli.store.repository import Repository


class RunnerError(RuntimeError):
    """The invocation could not go on (database refused a write, backend unreachable)."""


@contextlib.contextmanager
def _stop_on_signals():
    """For the duration, in the main thread (elsewhere: no-op): SIGINT raises
    KeyboardInterrupt and SIGTERM Terminated, both recorded in model.STOP_REQUESTED. Inside
    database-driver code the exception is deferred to the next stop_if_requested(), so no
    statement is cut in half; a stop request is never lost."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_signal(signum, frame):
        if signum == signal.SIGTERM:
            signal.signal(signal.SIGTERM, signal.SIG_IGN)   # a second one does not cut cleanup
        STOP_REQUESTED.append(signum)
        if not in_database_code(frame):
            raise stop_exception(signum)

    STOP_REQUESTED.clear()
    old_term = signal.signal(signal.SIGTERM, on_signal)
    old_int = signal.signal(signal.SIGINT, on_signal)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)
        signal.signal(signal.SIGINT, old_int)
        STOP_REQUESTED.clear()


def _db_message(exc: SQLAlchemyError) -> str:
    orig = getattr(exc, "orig", None) or exc
    text = str(orig).strip().splitlines()
    return f"{type(orig).__name__}: {text[0] if text else ''}"[:300]


def run_experiment(exp: ResolvedExperiment, repo: Repository, opts: RunOptions | None = None,
                   log: Callable[[str], None] = print,
                   progress: Callable[[RunOutcome], None] | None = None,
                   on_plan: Callable[[list[PlannedRun]], None] | None = None,
                   on_data: Callable[[int, str, float, float], None] | None = None,
                   solver: Solver | None = None,
                   stability: Callable | None = None) -> RunReport:
    """Plan and run every point of `exp` with `solver` (simulate(spec, sink) ->
    SimulationResult; a module-level function when workers > 1 or Dask; default
    helix_cli.driver.simulate). Afterwards the experiment's group_results are refreshed
    (helix_cli.analysis.groups) unless the run was interrupted. Returns a
    RunReport (exit_code 0 / 1 / 130 / 143); raises RunnerError when the database or the
    backend fails.

    log(message); progress(RunOutcome) after each finished run; on_plan(planned) once per
    round; on_data(run_id, label, t [s], duration [s]) after each committed sample batch.
    stability: the analysis of `protocol.kind: stability` points, analyse(point, on_point=,
    known=) -> StabilityResult (a module-level function when workers > 1 or Dask; default
    helix_cli.runner.stability.point_omega_b)."""
    opts = opts or RunOptions()
    if solver is None:
        solver = default_solver
    plans = build_experiment(exp)
    existing = repo.get_experiment(exp.name)
    if opts.dry_run:
        ad = AdaptiveRounds(exp)
        if ad.points and existing is not None:
            plans = build_experiment(exp, ad.seed(repo, existing.id))
        planned = plan_runs(repo, existing.id if existing else None, plans, opts)
        return RunReport(existing.id if existing else None, planned)
    coord = Coordinator(repo, opts, None, log, progress, on_data, stability)
    # before any row; a pool's workers spawn now and import while the run is planned
    conn = connect(opts.workers, opts.dask_scheduler, opts.dask_timeout, preload(exp))
    report = RunReport(None, [])
    try:
        with _stop_on_signals():
            try:
                _run(exp, repo, opts, log, on_plan, solver, conn, coord, report)
                stop_if_requested()
            except (KeyboardInterrupt, Terminated) as stop:
                report.interrupted_by_user = True
                report.signal = getattr(stop, "signum", signal.SIGINT)
                why = ("interrupted by the user (Ctrl-C)" if report.signal == signal.SIGINT
                       else f"the coordinating helix process got signal {report.signal} "
                       "(SIGTERM)")
                coord.interrupt_all(why)
            except SQLAlchemyError as exc:
                held = sorted(coord.running)
                try:
                    coord.interrupt_all("the database refused a write: " + _db_message(exc))
                    marked = f"; run(s) {held} marked interrupted" if held else ""
                except SQLAlchemyError:
                    marked = (f"; run(s) {held} are left 'running' (the next `helix run` "
                              "marks them stale)")
                raise RunnerError(f"database error during the run: {_db_message(exc)}"
                                  f"{marked}") from None
            except BaseException:
                coord.interrupt_all("the coordinating helix process stopped with an error")
                raise
    finally:
        conn.close()
    report.outcomes = coord.outcomes
    if report.experiment_id is not None and not report.interrupted_by_user:
        refresh_groups_after_run(repo, exp.name, log, ran=bool(report.outcomes))
    return report


STABILITY_MODULES = ("helix_cli.stability.spec",)


def preload(exp: ResolvedExperiment) -> tuple[str, ...]:
    """Modules a pool worker imports before its first task (processes.warm_up): the
    stability analysis (~0.9 s of imports, its compiled kernels included) when a point of
    `exp` is of kind 'stability'."""
    kinds = {getattr(p.protocol, "kind", None) for p in exp.points}
    return STABILITY_MODULES if "stability" in kinds else ()


def _run(exp: ResolvedExperiment, repo: Repository, opts: RunOptions, log, on_plan,
         solver: Solver, conn, coord: Coordinator, report: RunReport) -> None:
    stale = mark_stale(repo)
    if stale:
        log(f"marked {len(stale)} stale running run(s) interrupted: {stale}")
    exp_id, action = repo.upsert_experiment(
        exp.name, exp.description, exp.config_json(), [w.to_dict() for w in exp.warnings],
        exp.filename, __version__, git_commit())
    if action == "updated":
        log(f"experiment '{exp.name}': stored config updated (existing runs keep their params)")
    report.experiment_id, report.stale_marked = exp_id, stale
    coord.experiment_id = exp_id
    adaptive = AdaptiveRounds(exp)
    plans = build_experiment(exp)
    if adaptive.points:
        plans = build_experiment(exp, adaptive.seed(repo, exp_id))
    fresh: set[str] = set()
    reported: set[str] = set()
    first = True
    while True:
        planned = plan_runs(repo, exp_id, plans, opts, fresh)
        materialize(repo, exp_id, planned, opts, log, fresh)
        new = [p for p in planned if p.plan.run_key not in reported]
        reported.update(p.plan.run_key for p in new)
        report.planned.extend(new)
        if on_plan:
            rnd = max((p.plan.round for p in new), default=0)
            on_plan(new) if first else on_plan(new, round=rnd)
        todo = [p for p in new if p.todo]
        if todo:
            execute(coord, conn, todo, solver)
        fresh.update(p.plan.run_key for p in todo)
        first = False
        if not adaptive.advance(repo, exp_id, log):
            break
        plans = build_experiment(exp, adaptive.omega_plan)
    report.adaptive_notes = adaptive.notes

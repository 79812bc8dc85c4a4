"""Database operations used by the runner, the CLI and the reports.

Only the coordinating process of `helix run` writes. Every write is its own short
transaction, so a killed process leaves the database consistent (SQLite WAL).
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np
from sqlalchemy import Engine, delete, func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from helix_cli.scales import Scales
from helix_cli.store.models import (RUN_RESULT_EXTRA_KEYS, Experiment, GroupResult, Run,
                                    RunResult, SampleRow, SnapshotRow, StabilityResultRow,
                                    utcnow)
from helix_cli.store.records import GroupSummary, RunRecord, RunSummary, StabilityEvaluation
# the row builders live in rows.py (no SQLAlchemy there, for the workers); re-exported here
from helix_cli.store.rows import (SAMPLE_COLUMNS, SNAPSHOT_ARRAYS,  # noqa: F401
                                  STABILITY_COLUMNS, mode_positions, npy_bytes, npy_load,
                                  sample_row, snapshot_row, stability_row)

def _names(experiment: str | Iterable[str] | None) -> list[str] | None:
    if experiment is None:
        return None
    return [experiment] if isinstance(experiment, str) else list(experiment)


def _run_record(run: Run, experiment: str) -> RunRecord:
    params = run.params or {}
    return RunRecord(
        id=run.id, experiment=experiment, run_key=run.run_key, attempt=run.attempt,
        archived=bool(run.archived), status=run.status, stopped=run.stopped,
        message=run.message, protocol=run.protocol_kind, coords=dict(run.coords or {}),
        point_index=run.point_index, sub_index=run.sub_index,
        wall_distance_ratio=run.wall_distance_ratio, pitch_ratio=run.pitch_ratio,
        radius_ratio=run.radius_ratio, omega=run.omega, omega_bar=run.omega_bar,
        n_nodes=run.n_nodes, n_samples=run.n_samples, t_end=run.t_end,
        wall_seconds=run.wall_seconds, params=params, scales=Scales.from_params(params))


def _add_next_attempt(s, experiment_id: int, run_key: str, params: dict, coords: dict,
                      columns: dict, point_index: int, sub_index: int) -> int:
    """Add (in session s) the next `pending` attempt of (experiment, run_key), with the
    provenance of this process (helix, git commit and dirty flag, Python and library
    versions, host, pid: helix_cli.store.provenance); returns its id."""
    from helix_cli.store.provenance import provenance
    prov = provenance()
    last = s.scalar(select(func.max(Run.attempt)).where(
        Run.experiment_id == experiment_id, Run.run_key == run_key)) or 0
    run = Run(experiment_id=experiment_id, run_key=run_key, attempt=last + 1, params=params,
              coords=coords, point_index=point_index, sub_index=sub_index, status="pending",
              helix_version=prov["helix_version"], git_commit=prov["git_commit"],
              git_dirty=prov["git_dirty"], python_version=prov["python"], provenance=prov,
              **columns)
    s.add(run)
    s.flush()
    return run.id


# tables whose rows belong to one run (deleted with it)
_RUN_TABLES = (SampleRow, SnapshotRow, RunResult, StabilityResultRow)


def _stability_record(m, with_mode: bool) -> StabilityEvaluation:
    return StabilityEvaluation(
        id=m["id"], run_id=m["run_id"], omega=m["omega"], omega_bar=m["omega_bar"],
        sigma=m["sigma"], sigma_bar=m["sigma_bar"],
        multipliers=tuple(complex(a, b) for a, b in (m["multipliers"] or [])),
        span=m["span"], products=m["products"], evaluations=m["evaluations"],
        transient_periods=m["transient_periods"], orbit_residual=m["orbit_residual"],
        orbit_converged=None if m["orbit_converged"] is None else bool(m["orbit_converged"]),
        n_nodes=m["n_nodes"], wall_seconds=m["wall_seconds"],
        computed_in_run_id=m["computed_in_run_id"],
        mode=npy_load(m["mode"]) if with_mode else None)


class RunNotFound(LookupError):
    pass


class Repository:
    def __init__(self, engine: Engine):
        self.engine = engine
        self.Session = sessionmaker(engine, expire_on_commit=False)

    # ----------------------------------------------------------------- experiments
    def get_experiment(self, name: str) -> Experiment | None:
        with self.Session() as s:
            return s.scalars(select(Experiment).where(Experiment.name == name)).first()

    def upsert_experiment(self, name: str, description: str | None, config: dict,
                          warnings: list, source_path: str | None, helix_version: str,
                          git_commit: str | None) -> tuple[int, str]:
        """Create the experiment, or update its stored config. Returns (id, action) with
        action 'created' | 'unchanged' | 'updated' (runs keep their own params)."""
        with self.Session.begin() as s:
            exp = s.scalars(select(Experiment).where(Experiment.name == name)).first()
            if exp is None:
                exp = Experiment(name=name, description=description, config=config,
                                 warnings=warnings, source_path=source_path,
                                 helix_version=helix_version, git_commit=git_commit)
                s.add(exp)
                try:
                    s.flush()
                except IntegrityError:  # created concurrently by another helix
                    s.rollback()
                    return self.upsert_experiment(name, description, config, warnings,
                                                  source_path, helix_version, git_commit)
                return exp.id, "created"
            if exp.config == config and exp.warnings == warnings:
                return exp.id, "unchanged"
            exp.config, exp.warnings, exp.description = config, warnings, description
            exp.source_path, exp.updated_at = source_path, utcnow()
            exp.helix_version, exp.git_commit = helix_version, git_commit
            return exp.id, "updated"

    def list_experiments(self) -> list[Experiment]:
        with self.Session() as s:
            return list(s.scalars(select(Experiment).order_by(Experiment.id)))

    # ------------------------------------------------------------------------ runs
    def current_runs(self, experiment_id: int) -> dict[str, Run]:
        """Non-archived runs of an experiment by run_key."""
        with self.Session() as s:
            rows = s.scalars(select(Run).where(Run.experiment_id == experiment_id,
                                               Run.archived.is_(False)))
            return {r.run_key: r for r in rows}

    def create_run(self, experiment_id: int, run_key: str, params: dict, coords: dict,
                   columns: dict, point_index: int, sub_index: int) -> int:
        """A pending run row (the next attempt of the key), unconditionally; the runner uses
        `create_pending_run`, which is safe against concurrent creators."""
        with self.Session.begin() as s:
            return _add_next_attempt(s, experiment_id, run_key, params, coords, columns,
                                     point_index, sub_index)

    def current_run(self, experiment_id: int, run_key: str) -> Run | None:
        """The non-archived row of (experiment, run_key), if any."""
        with self.Session() as s:
            return s.scalars(select(Run).where(Run.experiment_id == experiment_id,
                                               Run.run_key == run_key,
                                               Run.archived.is_(False))
                             .order_by(Run.id.desc())).first()

    def create_pending_run(self, experiment_id: int, run_key: str, params: dict,
                           coords: dict, columns: dict, point_index: int, sub_index: int,
                           replaces: tuple[int, str] | None = None, discard: bool = False
                           ) -> int | None:
        """The new `pending` attempt of (experiment, run_key), safe against concurrent
        creators: None (nothing written) unless the current non-archived row is still
        `replaces` = (run id, status) as it was read (None: there is no such row). The replaced row is
        archived (or, with `discard`, deleted with its samples) in the same transaction.
        The experiment row is locked first (a no-op UPDATE: SQLite's write lock, a row
        lock in PostgreSQL), so check and insert are not interleaved with another
        creator's; the unique (experiment, run_key, attempt) key is the backstop."""
        try:
            with self.Session.begin() as s:
                s.execute(update(Experiment).where(Experiment.id == experiment_id)
                          .values(updated_at=Experiment.updated_at))
                cur = list(s.scalars(select(Run).where(
                    Run.experiment_id == experiment_id, Run.run_key == run_key,
                    Run.archived.is_(False))))
                if replaces is None:
                    if cur:
                        return None
                elif len(cur) != 1 or (cur[0].id, cur[0].status) != tuple(replaces):
                    return None
                elif discard:
                    for table in _RUN_TABLES:
                        s.execute(delete(table).where(table.run_id == replaces[0]))
                    s.execute(delete(Run).where(Run.id == replaces[0]))
                else:
                    s.execute(update(Run).where(Run.id == replaces[0]).values(archived=True))
                return _add_next_attempt(s, experiment_id, run_key, params, coords, columns,
                                         point_index, sub_index)
        except IntegrityError:   # the same attempt created concurrently
            return None

    def archive_run(self, run_id: int) -> None:
        with self.Session.begin() as s:
            s.execute(update(Run).where(Run.id == run_id).values(archived=True))

    def delete_run(self, run_id: int) -> None:
        """Delete a run with its samples, snapshots and results (explicit --discard-old)."""
        with self.Session.begin() as s:
            for table in _RUN_TABLES:
                s.execute(delete(table).where(table.run_id == run_id))
            s.execute(delete(Run).where(Run.id == run_id))

    def mark_running(self, run_id: int, host: str, pid: int, worker: str | None) -> None:
        now = utcnow()
        with self.Session.begin() as s:
            s.execute(update(Run).where(Run.id == run_id).values(
                status="running", started_at=now, heartbeat_at=now, host=host, pid=pid,
                worker=worker, message=None))

    def claim_run(self, run_id: int, host: str, pid: int, worker: str | None) -> bool:
        """Take a `pending` run for this process: one conditional UPDATE, so of several
        processes claiming the same row exactly one gets True."""
        now = utcnow()
        with self.Session.begin() as s:
            res = s.execute(update(Run).where(Run.id == run_id, Run.status == "pending")
                            .values(status="running", started_at=now, heartbeat_at=now,
                                    host=host, pid=pid, worker=worker, message=None))
            return res.rowcount == 1

    def worker_started(self, run_id: int, worker: str, host: str | None = None,
                       pid: int | None = None) -> None:
        """A claimed (running) run has begun in `worker` ("host:pid"); `host`/`pid`, when
        given, become the row's owner (a Dask worker on its own host)."""
        now = utcnow()
        values: dict[str, Any] = {"worker": worker, "started_at": now, "heartbeat_at": now}
        if host is not None:
            values.update(host=host, pid=pid)
        with self.Session.begin() as s:
            s.execute(update(Run).where(Run.id == run_id, Run.status == "running")
                      .values(**values))

    def heartbeat(self, run_ids: Iterable[int]) -> None:
        """Renew heartbeat_at of running rows."""
        ids = list(run_ids)
        if not ids:
            return
        with self.Session.begin() as s:
            s.execute(update(Run).where(Run.id.in_(ids), Run.status == "running")
                      .values(heartbeat_at=utcnow()))

    def finish_run(self, run_id: int, status: str, **fields: Any) -> None:
        with self.Session.begin() as s:
            n = s.scalar(select(func.count()).select_from(SampleRow).where(
                SampleRow.run_id == run_id))
            s.execute(update(Run).where(Run.id == run_id).values(
                status=status, finished_at=utcnow(), n_samples=n, **fields))

    def mark_interrupted(self, run_ids: Iterable[int], message: str) -> None:
        ids = list(run_ids)
        if not ids:
            return
        with self.Session.begin() as s:
            for rid in ids:
                n = s.scalar(select(func.count()).select_from(SampleRow).where(
                    SampleRow.run_id == rid))
                s.execute(update(Run).where(Run.id == rid, Run.status == "running").values(
                    status="interrupted", finished_at=utcnow(), message=message, n_samples=n))

    def running_runs(self) -> list[Run]:
        with self.Session() as s:
            return list(s.scalars(select(Run).where(Run.status == "running")))

    # ------------------------------------------------------------ samples, snapshots
    def add_samples(self, run_id: int, rows: list[dict]) -> None:
        """Insert sample rows (dicts from `sample_row`) in one transaction; heartbeat."""
        if not rows:
            return
        with self.Session.begin() as s:
            s.execute(SampleRow.__table__.insert(), [dict(r, run_id=run_id) for r in rows])
            s.execute(update(Run).where(Run.id == run_id).values(heartbeat_at=utcnow()))

    def add_snapshots(self, run_id: int, rows: list[dict]) -> None:
        if not rows:
            return
        with self.Session.begin() as s:
            s.execute(SnapshotRow.__table__.insert(), [dict(r, run_id=run_id) for r in rows])

    # ------------------------------------------------------------ stability results
    def add_stability_results(self, run_id: int, rows: list[dict]) -> None:
        """Insert stability_results rows (dicts from `stability_row`) of a run in one
        transaction (computed_in_run_id defaults to run_id); heartbeat."""
        if not rows:
            return
        with self.Session.begin() as s:
            s.execute(StabilityResultRow.__table__.insert(),
                      [dict(r, run_id=run_id, created_at=utcnow(),
                            computed_in_run_id=r.get("computed_in_run_id") or run_id)
                       for r in rows])
            s.execute(update(Run).where(Run.id == run_id).values(heartbeat_at=utcnow()))

    def stability_results(self, run_id: int, with_mode: bool = False
                          ) -> list[StabilityEvaluation]:
        """The evaluated omegas of a stability run, by omega (mode decoded on request)."""
        t = StabilityResultRow.__table__
        with self.engine.connect() as c:
            rows = c.execute(select(t).where(t.c.run_id == run_id).order_by(t.c.omega))
            return [_stability_record(r._mapping, with_mode) for r in rows]

    def reuse_stability_results(self, run_id: int) -> list[StabilityEvaluation]:
        """Take over into run `run_id` the stability_results of the other attempts of its
        (experiment, run_key) made after its newest completed one (interrupted or failed
        attempts of the current computation; a completed attempt, e.g. the one a --force
        replaces, and everything before it are not taken): their evaluated omegas are not
        computed again. The newest attempt's row per omega, keeping each row's
        computed_in_run_id and wall time. Returns every row the run then has (no modes)."""
        t = StabilityResultRow.__table__
        with self.Session.begin() as s:
            run = s.get(Run, run_id)
            mine = (Run.experiment_id == run.experiment_id, Run.run_key == run.run_key,
                    Run.id != run_id)
            done = s.scalar(select(func.max(Run.id)).where(*mine, Run.status == "completed"))
            others = list(s.scalars(select(Run.id).where(*mine, Run.id > (done or 0))))
            have = set(s.scalars(select(t.c.omega).where(t.c.run_id == run_id)))
            best: dict[float, dict] = {}
            if others:
                for r in s.execute(select(t).where(t.c.run_id.in_(others))
                                   .order_by(t.c.run_id)):
                    best[r.omega] = dict(r._mapping)
            new = []
            for w, r in best.items():
                if w in have:
                    continue
                r = {k: r[k] for k in STABILITY_COLUMNS}
                new.append(dict(r, run_id=run_id, created_at=utcnow()))
            if new:
                s.execute(t.insert(), new)
        return self.stability_results(run_id)

    def sample_rows(self, run_id: int) -> list[dict]:
        cols = [getattr(SampleRow, c) for c in SAMPLE_COLUMNS]
        with self.engine.connect() as c:
            res = c.execute(select(*cols).where(SampleRow.run_id == run_id)
                            .order_by(SampleRow.t, SampleRow.step, SampleRow.id))
            return [dict(r._mapping) for r in res]

    def sample_arrays(self, run_id: int) -> dict[str, np.ndarray]:
        rows = self.sample_rows(run_id)
        return {c: np.array([np.nan if r[c] is None else r[c] for r in rows], dtype=float)
                for c in SAMPLE_COLUMNS}

    def snapshots(self, run_id: int) -> list[dict]:
        """Snapshots of a run, arrays decoded (positions (N, 3) [m], theta (N-1,) [rad],
        fluid_force (N, 3) [N], strains or None, contact_force (N, 3) [N] or None)."""
        with self.Session() as s:
            rows = s.scalars(select(SnapshotRow).where(SnapshotRow.run_id == run_id)
                             .order_by(SnapshotRow.t))
            return [{"step": r.step, "t": r.t, "t_bar": r.t_bar, "n_nodes": r.n_nodes,
                     **{a: npy_load(getattr(r, a)) for a in SNAPSHOT_ARRAYS}} for r in rows]

    def count_snapshots(self, run_id: int) -> int:
        with self.Session() as s:
            return s.scalar(select(func.count()).select_from(SnapshotRow).where(
                SnapshotRow.run_id == run_id))

    # --------------------------------------------------------------------- results
    def save_result(self, run_id: int, summary: dict) -> None:
        """Store a run's summary (helix_cli.analysis.run_summary.summarize): its run_results
        columns, and the declared EXTRA_KEYS in run_results.extra; any other key is an
        error (ValueError naming it) rather than silently kept."""
        cols = set(RunResult.__table__.columns.keys()) - {"run_id", "computed_at"}
        extras = RUN_RESULT_EXTRA_KEYS
        unknown = sorted(k for k in summary if k not in cols and k not in extras)
        if unknown:
            raise ValueError(f"run {run_id}: summary keys {unknown} are neither run_results "
                             f"columns nor declared extras {extras}")
        values = {k: v for k, v in summary.items() if k in cols}
        values["extra"] = {k: v for k, v in summary.items() if k in extras} or None
        with self.Session.begin() as s:
            s.execute(delete(RunResult).where(RunResult.run_id == run_id))
            s.add(RunResult(run_id=run_id, **values))

    def results_for(self, run_ids: list[int]) -> dict[int, RunResult]:
        if not run_ids:
            return {}
        with self.Session() as s:
            rows = s.scalars(select(RunResult).where(RunResult.run_id.in_(list(run_ids))))
            return {r.run_id: r for r in rows}

    def result(self, run_id: int) -> RunResult | None:
        with self.Session() as s:
            return s.get(RunResult, run_id)

    # ------------------------------------------------------------ typed read records
    def experiment_configs(self) -> dict[str, dict]:
        """Stored config of every experiment by name (raises the driver's error, e.g.
        OperationalError, when the database has no helix tables)."""
        with self.engine.connect() as c:
            return {r[0]: r[1] or {} for r in c.execute(select(Experiment.name,
                                                                Experiment.config))}

    def run_records(self, experiment: str | Iterable[str] | None = None, *,
                    run_ids: Iterable[int] | None = None, include_archived: bool = False
                    ) -> list[RunRecord]:
        """Runs (any status) as RunRecord, ordered by id: of these experiments (a name or
        names; None = all), and/or with these ids; archived attempts only on request."""
        q = select(Run, Experiment.name).join(Experiment).order_by(Run.id)
        names = _names(experiment)
        if names is not None:
            q = q.where(Experiment.name.in_(names))
        if run_ids is not None:
            q = q.where(Run.id.in_(list(run_ids)))
        if not include_archived:
            q = q.where(Run.archived.is_(False))
        with self.Session() as s:
            return [_run_record(r, n) for r, n in s.execute(q)]

    def summaries(self, run_ids: Iterable[int]) -> dict[int, RunSummary]:
        """run_results rows of these runs as RunSummary, by run id (runs without a row are
        absent)."""
        ids = list(run_ids)
        if not ids:
            return {}
        cols = RunSummary.columns()
        out = {}
        with self.engine.connect() as c:
            for r in c.execute(select(*[getattr(RunResult, k) for k in cols])
                               .where(RunResult.run_id.in_(ids))):
                d = dict(r._mapping)
                d["extra"] = d.get("extra") or {}
                d["buckled"] = bool(d["buckled"])
                out[d["run_id"]] = RunSummary(**d)
        return out

    def group_summaries(self, experiment: str) -> list[GroupSummary]:
        """group_results rows of one experiment as GroupSummary, in stored order, each with
        the Scales of its runs (None when its runs do not share one)."""
        with self.Session() as s:
            rows = s.execute(select(GroupResult).join(Experiment)
                             .where(Experiment.name == experiment)
                             .order_by(GroupResult.id)).scalars().all()
            ids = sorted({int(i) for g in rows for i in (g.run_ids or [])})
            params = dict(s.execute(select(Run.id, Run.params).where(Run.id.in_(ids))).all()) \
                if ids else {}
        out = []
        for g in rows:
            sc = {Scales.from_params(params[i]) for i in (g.run_ids or []) if i in params}
            d = {c: getattr(g, c) for c in GroupResult.__table__.columns.keys()
                 if c != "experiment_id"}
            d.update(run_ids=tuple(int(i) for i in (g.run_ids or [])),
                     flags=tuple(g.flags or ()), experiment=experiment,
                     scales=sc.pop() if len(sc) == 1 else None)
            out.append(GroupSummary(**d))
        return out

    def replace_group_results(self, experiment: str, rows: list[dict]) -> None:
        """Replace every group_results row of an experiment by `rows` (dicts keyed by the
        group_results columns), in one transaction. KeyError: no such experiment."""
        with self.Session.begin() as s:
            exp_id = s.execute(select(Experiment.id).where(Experiment.name == experiment)
                               ).scalar()
            if exp_id is None:
                raise KeyError(f"no experiment named {experiment!r}")
            s.execute(delete(GroupResult).where(GroupResult.experiment_id == exp_id))
            for r in rows:
                s.add(GroupResult(experiment_id=exp_id, **r))

    def snapshot_times(self, run_id: int) -> list[tuple[int, float, float]]:
        """(snapshot id, t [s], t_bar) of a run's snapshots, ordered by t."""
        with self.engine.connect() as c:
            return [(r[0], r[1], r[2]) for r in c.execute(
                select(SnapshotRow.id, SnapshotRow.t, SnapshotRow.t_bar)
                .where(SnapshotRow.run_id == run_id).order_by(SnapshotRow.t))]

    def snapshot(self, snapshot_id: int) -> dict[str, Any]:
        """One snapshot by id, arrays decoded: positions (N, 3) [m], theta (N-1,) [rad],
        fluid_force (N, 3) [N] (force of the fluid ON the rod), strains or None,
        contact_force (N, 3) [N] (wall + self-contact force on each node) or None."""
        with self.engine.connect() as c:
            m = c.execute(select(SnapshotRow.__table__)
                          .where(SnapshotRow.id == snapshot_id)).one()._mapping
        return {"id": m["id"], "run_id": m["run_id"], "step": m["step"], "t": m["t"],
                "t_bar": m["t_bar"], "n_nodes": m["n_nodes"],
                **{a: npy_load(m[a]) for a in SNAPSHOT_ARRAYS}}

    # --------------------------------------------------------------------- queries
    def list_runs(self, experiment: str | None = None, status: str | None = None,
                  include_archived: bool = False, limit: int | None = None
                  ) -> list[tuple[Run, str]]:
        q = select(Run, Experiment.name).join(Experiment).order_by(Run.id)
        if experiment:
            q = q.where(Experiment.name == experiment)
        if status:
            q = q.where(Run.status == status)
        if not include_archived:
            q = q.where(Run.archived.is_(False))
        if limit:
            q = q.limit(limit)
        with self.Session() as s:
            return [(r, n) for r, n in s.execute(q)]

    def find_run(self, ref: str | int) -> tuple[Run, str]:
        """A run by id, or by a unique prefix of its run_key (non-archived preferred)."""
        with self.Session() as s:
            ref_s = str(ref).strip()
            if ref_s.isascii() and ref_s.isdigit() and int(ref_s) < 2**63:  # an SQL BIGINT
                row = s.execute(select(Run, Experiment.name).join(Experiment)
                                .where(Run.id == int(ref_s))).first()
                if row is not None:
                    return row[0], row[1]
            if 4 <= len(ref_s) <= 64 and all(c in "0123456789abcdef" for c in ref_s.lower()):
                rows = s.execute(select(Run, Experiment.name).join(Experiment)
                                 .where(Run.run_key.like(ref_s.lower() + "%"))
                                 .order_by(Run.archived, Run.id.desc())).all()
                current = [r for r in rows if not r[0].archived]
                pick = current or rows
                if len(pick) == 1 or (pick and len({r[0].run_key for r in pick}) == 1
                                      and not pick[0][0].archived):
                    return pick[0][0], pick[0][1]
                if len(pick) > 1:
                    raise RunNotFound(f"run key prefix '{ref_s}' is ambiguous "
                                      f"({len(pick)} runs); give more characters or the id")
        raise RunNotFound(f"no run with id or run_key prefix '{ref}'")

"""The public Python API of helix (docs/python-api.md lists every name).

    from helix_cli import api
    exp = api.load_experiment("experiments/quickstart.yaml")   # or a dict
    db = api.run(exp)                         # a temporary database; or db="results.sqlite"
    runs = db.runs()                          # [RunRecord]; db.runs(frame=True) -> DataFrame
    db.summary(runs[0])                       # RunSummary (buckled, tau, steady means)
    s = db.samples(runs[0].id)                # {column: (n,) array}; frame=True -> DataFrame
    snaps = db.snapshots(runs[0].id)          # [SnapshotRecord]
    db.groups()                               # [GroupSummary]
    db.figure("S2", "out/")                   # the paper's figure from these runs

The module functions runs / samples / snapshots / groups / figure do the same on a database
named by URL or path (`db=`, default $HELIX_DB, else db/helix.sqlite). Units are SI unless a
name ends in `_bar` (normalized, Eqs. 21-23). pandas is optional: only `frame=True` needs it.

Records are the store's typed records (helix_cli.store.records), read through
helix_cli.store.repository.Repository; plain frozen dataclasses holding no database session.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable

import numpy as np

from helix_cli.config.errors import ConfigError

__all__ = ["ConfigError", "Experiment", "load_experiment", "validate", "run", "Database",
           "open_database", "RunRecord", "RunSummary", "SnapshotRecord", "GroupSummary",
           "runs", "samples", "snapshots", "groups", "figure"]


# ------------------------------------------------------------------------- experiments
@dataclass(frozen=True)
class Experiment:
    """A validated experiment: name, description, the number of runs it plans, the
    resolved parameters of each sweep point (SI, as stored with each run) and warnings."""

    name: str
    description: str | None
    n_points: int
    n_runs: int
    points: tuple[dict, ...]
    warnings: tuple[str, ...]
    resolved: Any            # helix_cli.config.resolve.ResolvedExperiment (for run())

    def __repr__(self) -> str:
        return (f"Experiment(name={self.name!r}, n_points={self.n_points}, "
                f"n_runs={self.n_runs}, warnings={len(self.warnings)})")


def load_experiment(source: str | Path | dict) -> Experiment:
    """Load and validate an experiment from a YAML file (path) or a dict of the same shape
    (docs/experiment-file.md). Raises ConfigError (its `issues` list every error; str() is
    one line per error) when it is invalid."""
    from helix_cli.config.resolve import resolve_data, resolve_file
    from helix_cli.protocols.build import build_experiment
    if isinstance(source, dict):
        exp = resolve_data(source, filename="<dict>")
    elif isinstance(source, (str, Path)):
        if not Path(source).exists():
            raise FileNotFoundError(f"experiment file {source} does not exist")
        exp = resolve_file(source)
    else:
        raise TypeError(f"load_experiment: expected a path or a dict, got {type(source)!r}")
    plans = build_experiment(exp)
    return Experiment(name=exp.name, description=exp.description, n_points=len(exp.points),
                      n_runs=len(plans), points=tuple(p.to_json() for p in exp.points),
                      warnings=tuple(w.format(exp.filename) for w in exp.warnings),
                      resolved=exp)


def validate(source: str | Path | dict) -> list[str]:
    """The errors of an experiment file or dict, one string each ([] when valid)."""
    try:
        load_experiment(source)
    except ConfigError as exc:
        return [i.format(exc.filename) for i in exc.issues]
    return []


# ---------------------------------------------------------------------------- records
# The store's typed records are the API's (one definition): RunRecord (a runs row with its
# experiment and Scales), RunSummary (its run_results row), GroupSummary (a group_results
# row). SnapshotRecord is the typed form of a stored snapshot.
from helix_cli.store.records import GroupSummary, RunRecord, RunSummary  # noqa: E402


@dataclass(frozen=True)
class SnapshotRecord:
    """The rod at one instant: t [s], t_bar, positions (N, 3) [m], theta (N-1,) [rad],
    fluid_force (N, 3) [N] (force of the fluid on each node), stretch_strain (N-1,),
    bend_strain (N-2,), twist_strain (N-2,) (None when not stored)."""

    run_id: int
    step: int
    t: float
    t_bar: float
    positions: np.ndarray
    theta: np.ndarray
    fluid_force: np.ndarray
    stretch_strain: np.ndarray | None
    bend_strain: np.ndarray | None
    twist_strain: np.ndarray | None

    @property
    def n_nodes(self) -> int:
        return int(self.positions.shape[0])


# run columns of a runs DataFrame, and the run_results columns joined to them
_RUN_FRAME = ("id", "experiment", "run_key", "attempt", "archived", "status", "stopped",
              "protocol", "omega", "omega_bar", "wall_distance_ratio", "pitch_ratio",
              "radius_ratio", "n_nodes", "n_samples", "t_end", "wall_seconds", "message")
_SUMMARY_FRAME = ("buckled", "tau", "tau_bar", "f_p_bar_mean", "h_bar_mean", "h_bar_min")


def _frame(rows):
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("frame=True needs pandas: pip install pandas (or "
                          "pip install 'helix-sim[pandas]')") from None
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- database
class Database:
    """A results database (SQLAlchemy URL or SQLite path). `Database(None)` is a new
    temporary SQLite database, deleted by close() or when the interpreter exits."""

    def __init__(self, db: str | Path | None = None, create: bool = False):
        from helix_cli.store.engine import make_engine, resolve_url, sqlite_path
        from helix_cli.store.repository import Repository
        self._tmp = None
        if db is None:
            self._tmp = tempfile.mkdtemp(prefix="helix-")
            atexit.register(shutil.rmtree, self._tmp, True)
            db = str(Path(self._tmp) / "helix.sqlite")
            create = True
        self.url = resolve_url(str(db))
        path = sqlite_path(self.url)
        if not create and path is not None and not path.exists():
            raise FileNotFoundError(f"no database at {path} (run an experiment into it "
                                    "first: api.run(exp, db=...))")
        self.repo = Repository(make_engine(self.url, create=True))

    def __repr__(self) -> str:
        return f"Database({self.url!r}{', temporary' if self._tmp else ''})"

    def close(self) -> None:
        self.repo.engine.dispose()
        if self._tmp:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> "Database":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ queries
    def _run_id(self, run: int | str | RunRecord) -> int:
        if isinstance(run, RunRecord):
            return run.id
        from helix_cli.store.repository import RunNotFound
        try:
            r, _ = self.repo.find_run(run)
        except RunNotFound as exc:
            raise LookupError(str(exc)) from None
        return r.id

    def run(self, run: int | str) -> RunRecord:
        """One run by id or run_key prefix (LookupError when there is none)."""
        (rec,) = self.repo.run_records(run_ids=[self._run_id(run)], include_archived=True)
        return rec

    def runs(self, experiment: str | None = None, status: str | None = None,
             include_archived: bool = False, frame: bool = False):
        """Runs ordered by id: [RunRecord], or a DataFrame (one row per run, with the
        run_results columns buckled, tau, tau_bar, f_p_bar_mean, h_bar_mean, h_bar_min)
        with frame=True."""
        recs = [r for r in self.repo.run_records(experiment, include_archived=include_archived)
                if status is None or r.status == status]
        if not frame:
            return recs
        summ = self.repo.summaries([r.id for r in recs])
        return _frame([{**{k: getattr(r, k) for k in _RUN_FRAME},
                        **{k: getattr(summ[r.id], k) if r.id in summ else None
                           for k in _SUMMARY_FRAME}} for r in recs])

    def summary(self, run: int | str | RunRecord) -> RunSummary | None:
        """The derived results of a run (its run_results row: buckled, tau [s], tau_bar,
        steady means of F_p and h_bar, ...), or None when it has none (not completed)."""
        rid = self._run_id(run)
        return self.repo.summaries([rid]).get(rid)

    def samples(self, run: int | str | RunRecord, frame: bool = False):
        """The time series of a run: {column: (n_samples,) float array} (NaN = not
        measured; columns of store.repository.SAMPLE_COLUMNS), or a DataFrame."""
        a = self.repo.sample_arrays(self._run_id(run))
        return _frame(a) if frame else a

    def snapshots(self, run: int | str | RunRecord, frame: bool = False):
        """The stored snapshots of a run in time order: [SnapshotRecord]; with frame=True a
        long DataFrame, one row per snapshot and node (t_bar, node, x, y, z [m],
        f_x, f_y, f_z [N])."""
        rid = self._run_id(run)
        recs = [SnapshotRecord(run_id=rid, step=s["step"], t=s["t"], t_bar=s["t_bar"],
                               positions=s["positions"], theta=s["theta"],
                               fluid_force=s["fluid_force"],
                               stretch_strain=s["stretch_strain"],
                               bend_strain=s["bend_strain"], twist_strain=s["twist_strain"])
                for s in self.repo.snapshots(rid)]
        if not frame:
            return recs
        rows = [{"run_id": rid, "t": s.t, "t_bar": s.t_bar, "node": i,
                 "x": p[0], "y": p[1], "z": p[2], "f_x": f[0], "f_y": f[1], "f_z": f[2]}
                for s in recs for i, (p, f) in enumerate(zip(s.positions, s.fluid_force))]
        return _frame(rows)

    def stability_results(self, run: int | str | RunRecord, frame: bool = False,
                          mode: bool = False):
        """The evaluated omegas of a `protocol.kind: stability` run (table stability_results),
        by omega: [StabilityEvaluation] (mode=True: with the complex (N, 3) leading mode), or
        a DataFrame of the scalar columns (multipliers as complex tuples)."""
        recs = self.repo.stability_results(self._run_id(run), with_mode=mode)
        if not frame:
            return recs
        return _frame([{f.name: getattr(e, f.name) for f in fields(e) if f.name != "mode"}
                       for e in recs])

    def groups(self, experiment: str | None = None, refresh: bool = False,
               frame: bool = False):
        """Per-group omega_b, C_tau, F_M (table group_results): [GroupSummary] or a
        DataFrame. refresh=True recomputes them from the stored runs first."""
        names = [e.name for e in self.repo.list_experiments()]
        if experiment is not None and experiment not in names:
            raise LookupError(f"no experiment {experiment!r} (have: {', '.join(names)})")
        chosen = [experiment] if experiment else names
        if refresh:
            from helix_cli.analysis.groups import refresh_groups
            for n in chosen:
                refresh_groups(self.repo, n)
        recs = [g for n in chosen for g in self.repo.group_summaries(n)]
        if not frame:
            return recs
        return _frame([{f.name: getattr(g, f.name) for f in fields(g) if f.name != "scales"}
                       for g in recs])

    def convergence(self, experiment: str | None = None, refresh: bool = False,
                    frame: bool = False):
        """Richardson estimates of converged steady observables (numerics.richardson;
        run_results.extra['richardson']): one dict per convergence set and observable
        (analysis.richardson.ROW_COLUMNS: x_inf, error = abs(X_fine - X_inf), order, ...), or a
        DataFrame. refresh=True recomputes them from the stored runs first."""
        from helix_cli.analysis.richardson import estimate_rows, refresh_richardson
        names = [e.name for e in self.repo.list_experiments()]
        if experiment is not None and experiment not in names:
            raise LookupError(f"no experiment {experiment!r} (have: {', '.join(names)})")
        if refresh:
            for n in [experiment] if experiment else names:
                refresh_richardson(self.repo, n)
        rows = estimate_rows(self.repo, experiment)
        return _frame(rows) if frame else rows

    def figure(self, figure_id: str, out_dir: str | Path, experiments: list[str] | None = None,
               partial: bool = False, reference: str | None = None,
               method: str | None = None):
        """Make figure `figure_id` of the paper (helix report --figure) into out_dir;
        method: Figs. 7 and 8, 'tau' | 'stability' | 'both' (helix report --method).
        Returns helix_cli.report.common.ReportResult: status 0 = complete, 1 = runs
        missing (see .missing), 2 = bad input; .paths the files written, .summary rows."""
        from helix_cli.report import make_figure
        return make_figure(figure_id, self.url, Path(out_dir), reference,
                           experiments=experiments, partial=partial, quiet=True,
                           method=method)


def open_database(db: str | Path | None = None) -> Database:
    """An existing results database (None: $HELIX_DB, else db/helix.sqlite)."""
    from helix_cli.store.engine import resolve_url
    return Database(resolve_url(None if db is None else str(db)))


# -------------------------------------------------------------------------------- run
def run(experiment: Experiment | str | Path | dict, db: str | Path | Database | None = None,
        workers: int = 1, retry_failed: bool = False, force: bool = False,
        log: Callable[[str], None] | None = None) -> Database:
    """Run every point of an experiment that is not completed in `db` yet (as `helix run`:
    resume, skip completed) and recompute its group_results. db: a URL or path (created if
    missing), a Database, or None for a new temporary database. Returns the Database;
    its .last_report is the runner's RunReport (exit_code 0 = all completed)."""
    from helix_cli.runner import RunOptions, run_experiment
    exp = experiment if isinstance(experiment, Experiment) else load_experiment(experiment)
    if workers < 1:
        raise ValueError(f"workers = {workers}: must be >= 1")
    database = db if isinstance(db, Database) else Database(db, create=True)
    report = run_experiment(exp.resolved, database.repo,
                            RunOptions(workers=workers, retry_failed=retry_failed, force=force),
                            log=log or (lambda _msg: None))
    database.last_report = report     # group_results were refreshed by the runner
    return database


# ------------------------------------------------------- module-level query functions
def runs(db: str | Path | None = None, **kw):
    """open_database(db).runs(**kw)."""
    return open_database(db).runs(**kw)


def samples(run: int | str, db: str | Path | None = None, frame: bool = False):
    """open_database(db).samples(run, frame)."""
    return open_database(db).samples(run, frame=frame)


def snapshots(run: int | str, db: str | Path | None = None, frame: bool = False):
    """open_database(db).snapshots(run, frame)."""
    return open_database(db).snapshots(run, frame=frame)


def groups(db: str | Path | None = None, **kw):
    """open_database(db).groups(**kw)."""
    return open_database(db).groups(**kw)


def figure(figure_id: str, out_dir: str | Path, db: str | Path | None = None, **kw):
    """open_database(db).figure(figure_id, out_dir, **kw)."""
    return open_database(db).figure(figure_id, out_dir, **kw)

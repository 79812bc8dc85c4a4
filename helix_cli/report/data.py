"""Read runs, samples, snapshots and run_results from the results database (SQLAlchemy) and
build the plain records the analysis functions expect.

Nothing here simulates: a report only reads what `helix run` stored. Units are SI as stored
(omega [rad/s], t [s], forces [N]); `*_bar` columns are normalized (Eqs. 21-23).

Which runs a figure uses is decided by experiment name (see `ReportData.pick_experiments`):
each figure has default names (e.g. 'fig5'), and falls back to the reduced variant
('fig5-reduced') when the full one is not in the database. Within the chosen experiments
only non-archived runs count; a run_key present in two chosen experiments is used once.

Records for `helix_cli.analysis.shifts.summarize_groups` (see its module docstring) are built
from `runs` + `run_results` of completed runs, plus two quantities computed here from the
samples, as docs/analysis.md asks of the report layer:
  inversion_error_mean: the NaN-ignoring mean of the `inversion_error` samples over the whole
      run (Sec. S1.1, "the mean of this error, E, across all the time steps"); None when
      every sample is NaN/NULL (no inversion, e.g. RFT);
  omega_b_ramp: for ramp runs, `ramp_buckling_velocity(omega, h_bar)` of the samples.
A completed run without a run_results row gets its summary recomputed in memory with
`helix_cli.analysis.run_summary.summarize` (flagged in `ReportData.notes`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np
from sqlalchemy import Engine, select
from sqlalchemy.exc import OperationalError, ProgrammingError
from sqlalchemy.orm import Session

from helix_cli.analysis.buckling import ramp_buckling_velocity
from helix_cli.analysis.run_summary import summarize
from helix_cli.scales import Scales
from helix_cli.store.engine import make_engine, resolve_url, sqlite_path
from helix_cli.store.models import Experiment, Run, RunResult, SampleRow, SnapshotRow
from helix_cli.store.repository import SAMPLE_COLUMNS, SNAPSHOT_ARRAYS, npy_load

__all__ = ["RunInfo", "ReportData", "DatabaseMissing", "open_report_data", "fmt_dbar",
           "same_value", "expected_groups"]

RESULT_COLUMNS = tuple(c for c in RunResult.__table__.columns.keys()
                       if c not in ("run_id", "computed_at"))


class DatabaseMissing(RuntimeError):
    """The database file does not exist or has no helix tables."""


def same_value(a: float | None, b: float | None, rel: float = 1e-6) -> bool:
    """Equality of two ratios (D_bar, pitch_ratio, ...) with None = no wall / unset."""
    if a is None or b is None:
        return a is None and b is None
    if not (math.isfinite(a) and math.isfinite(b)):
        return a == b
    return math.isclose(a, b, rel_tol=rel, abs_tol=1e-12)


def fmt_dbar(d: float | None) -> str:
    """'inf' for no wall, else the D_bar value."""
    return "inf" if d is None else f"{d:.4g}"


@dataclass
class RunInfo:
    """One non-archived run row with its experiment name and (if any) its run_results row
    as a dict. `result_recomputed` is True when the summary was computed here from samples."""

    id: int
    experiment: str
    run_key: str
    status: str
    message: str | None
    protocol: str | None
    omega: float | None
    omega_bar: float | None
    wall_distance_ratio: float | None
    pitch_ratio: float | None
    radius_ratio: float | None
    params: dict
    coords: dict
    n_nodes: int | None
    t_end: float | None
    result: dict | None = None
    result_recomputed: bool = False
    stopped: str | None = None          # runs.stopped: duration | h_bar_threshold | wall_contact

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def scales(self) -> Scales:
        """Scales of the run's rod and fluid (EI, l, mu from the stored params)."""
        rod, fl = self.params["rod"], self.params["fluid"]
        return Scales(EI=float(rod["EI"]), axial_length=float(rod["axial_length"]),
                      viscosity=float(fl["viscosity"]))

    @property
    def duration(self) -> float | None:
        d = (self.params.get("protocol") or {}).get("duration")
        return None if d is None else float(d)

    @property
    def wall(self) -> dict | None:
        return self.params.get("wall")

    def label(self) -> str:
        parts = [f"run {self.id}", f"D_bar={fmt_dbar(self.wall_distance_ratio)}"]
        if self.omega_bar is not None:
            parts.append(f"omega_bar={self.omega_bar:.4g}")
        if self.pitch_ratio is not None:
            parts.append(f"lambda/l={self.pitch_ratio:.4g}")
        if self.radius_ratio is not None:
            parts.append(f"r_h/l={self.radius_ratio:.4g}")
        return ", ".join(parts)


def _float_or_none(v) -> float | None:
    if v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def _first_line(message: str, limit: int = 200) -> str:
    """The first non-empty line of a stored run message (the runner stores tracebacks)."""
    line = next((x.strip() for x in message.splitlines() if x.strip()), "")
    return line if len(line) <= limit else line[:limit - 3] + "..."


def expected_groups(config: dict) -> list[dict]:
    """The (geometry, D_bar) groups an experiment's stored config plans, with the number of
    runs each should have: [{pitch_ratio, radius_ratio, wall_distance_ratio, n_runs}]."""
    groups: list[dict] = []
    for pt in (config or {}).get("points", []):
        p = pt.get("params") or {}
        rod, wall, proto = p.get("rod") or {}, p.get("wall"), p.get("protocol") or {}
        key = (_float_or_none(rod.get("pitch_ratio")), _float_or_none(rod.get("radius_ratio")),
               None if wall is None else _float_or_none(wall.get("distance_ratio")))
        n = len(proto.get("omegas") or []) if proto.get("kind") == "buckling_time" else 1
        for g in groups:
            if all(same_value(a, b) for a, b in zip(key, (g["pitch_ratio"], g["radius_ratio"],
                                                          g["wall_distance_ratio"]))):
                g["n_runs"] += n
                break
        else:
            groups.append({"pitch_ratio": key[0], "radius_ratio": key[1],
                           "wall_distance_ratio": key[2], "n_runs": n})
    return groups


class ReportData:
    """Read-only access to a results database for the reports (caches what it reads)."""

    def __init__(self, engine: Engine):
        self.engine = engine
        self.notes: list[str] = []
        self._samples: dict[int, dict[str, np.ndarray]] = {}
        self._experiments: dict[str, Experiment] | None = None

    # ------------------------------------------------------------------ experiments
    def experiments(self) -> dict[str, Experiment]:
        if self._experiments is None:
            try:
                with self.engine.connect() as c:
                    rows = c.execute(select(Experiment.id, Experiment.name, Experiment.config,
                                            Experiment.source_path)).all()
            except (OperationalError, ProgrammingError) as exc:
                raise DatabaseMissing(f"the database has no helix tables ({exc.orig})") from None
            self._experiments = {r.name: r for r in rows}
        return self._experiments

    def pick_experiments(self, defaults: Iterable[str], explicit: Iterable[str] | None = None
                         ) -> tuple[list[str], list[str]]:
        """Experiment names to read, and messages about those that are absent.

        explicit: use exactly these (each must exist). Otherwise for each default name use
        it if present, else '<name>-reduced' if present, else report it missing.
        """
        have = self.experiments()
        names, missing = [], []
        if explicit:
            for n in explicit:
                (names if n in have else missing).append(n)
            missing = [f"experiment '{n}' is not in the database" for n in missing]
            return names, missing
        for n in defaults:
            if n in have:
                names.append(n)
            elif f"{n}-reduced" in have:
                names.append(f"{n}-reduced")
                self.notes.append(f"using the reduced experiment '{n}-reduced' "
                                  f"('{n}' is not in the database)")
            else:
                missing.append(f"experiment '{n}' (or '{n}-reduced') is not in the database: "
                               f"run `helix run experiments/{n}.yaml` (or "
                               f"experiments/reduced/{n}.yaml)")
        return names, missing

    def experiment_config(self, name: str) -> dict:
        return self.experiments()[name].config or {}

    # ------------------------------------------------------------------------- runs
    def runs(self, experiment_names: Iterable[str], dedupe: bool = True) -> list[RunInfo]:
        """Non-archived runs of the experiments (any status), ordered by id. With dedupe a
        run_key present in several of the experiments is kept once: its completed row if
        there is one, else the first."""
        names = list(experiment_names)
        if not names:
            return []
        where = (Experiment.name.in_(names), Run.archived.is_(False))
        q = select(Run, Experiment.name).join(Experiment).where(*where).order_by(Run.id)
        rq = (select(RunResult.run_id, *[getattr(RunResult, c) for c in RESULT_COLUMNS])
              .join(Run, RunResult.run_id == Run.id).join(Experiment).where(*where))
        with Session(self.engine) as s:
            rows = s.execute(q).all()
            res = {}
            for rr in s.execute(rq):
                d = dict(rr._mapping)
                res[d.pop("run_id")] = d
            s.expunge_all()
        out = [RunInfo(
            id=run.id, experiment=exp, run_key=run.run_key, status=run.status,
            message=run.message, protocol=run.protocol_kind, omega=run.omega,
            omega_bar=run.omega_bar, wall_distance_ratio=run.wall_distance_ratio,
            pitch_ratio=run.pitch_ratio, radius_ratio=run.radius_ratio,
            params=run.params or {}, coords=run.coords or {}, n_nodes=run.n_nodes,
            t_end=run.t_end, result=res.get(run.id), stopped=run.stopped) for run, exp in rows]
        if not dedupe:
            return out
        best: dict[str, RunInfo] = {}
        for r in out:
            b = best.get(r.run_key)
            if b is None or (r.completed and not b.completed):
                best[r.run_key] = r
        keep = {id(r) for r in best.values()}
        return [r for r in out if id(r) in keep]

    # ---------------------------------------------------------------------- samples
    def samples(self, run_id: int) -> dict[str, np.ndarray]:
        """Sample columns of a run as float arrays (NULL -> NaN), ordered by t."""
        if run_id not in self._samples:
            cols = [getattr(SampleRow, c) for c in SAMPLE_COLUMNS]
            with self.engine.connect() as c:
                rows = c.execute(select(*cols).where(SampleRow.run_id == run_id)
                                 .order_by(SampleRow.t, SampleRow.step, SampleRow.id)).all()
            arr = np.array([[np.nan if v is None else float(v) for v in r] for r in rows],
                           dtype=float).reshape(len(rows), len(SAMPLE_COLUMNS))
            self._samples[run_id] = {c: arr[:, i] for i, c in enumerate(SAMPLE_COLUMNS)}
        return self._samples[run_id]

    def snapshot_times(self, run_id: int) -> list[tuple[int, float, float]]:
        """(snapshot id, t [s], t_bar) of a run, ordered by t."""
        with self.engine.connect() as c:
            return [(r[0], r[1], r[2]) for r in c.execute(
                select(SnapshotRow.id, SnapshotRow.t, SnapshotRow.t_bar)
                .where(SnapshotRow.run_id == run_id).order_by(SnapshotRow.t))]

    def snapshot(self, snapshot_id: int) -> dict[str, Any]:
        """One snapshot, arrays decoded: positions (N, 3) [m], theta (N-1,) [rad],
        fluid_force (N, 3) [N] (force of the fluid ON the rod), strains or None."""
        with self.engine.connect() as c:
            r = c.execute(select(SnapshotRow.__table__)
                          .where(SnapshotRow.id == snapshot_id)).one()
        m = r._mapping
        return {"id": m["id"], "run_id": m["run_id"], "step": m["step"], "t": m["t"],
                "t_bar": m["t_bar"], "n_nodes": m["n_nodes"],
                **{a: npy_load(m[a]) for a in SNAPSHOT_ARRAYS}}

    def nearest_snapshots(self, run_id: int, t_bars: Iterable[float]
                          ) -> list[dict[str, Any] | None]:
        """For each requested t_bar the snapshot nearest in t_bar (None if the run has none)."""
        times = self.snapshot_times(run_id)
        out = []
        for tb in t_bars:
            if not times:
                out.append(None)
                continue
            sid = min(times, key=lambda x: abs(x[2] - tb))[0]
            out.append(self.snapshot(sid))
        return out

    # ---------------------------------------------------------------------- results
    def result_of(self, run: RunInfo) -> dict | None:
        """run_results of a completed run; recomputed in memory from samples if absent."""
        if run.result is None and run.completed:
            s = self.samples(run.id)
            if s["t"].size:
                out = run.params.get("output") or {}
                run.result = summarize(
                    {k: s[k] for k in ("t", "t_bar", "h_bar", "f_p", "f_p_bar",
                                       "inversion_error", "f_r", "torque", "omega")},
                    threshold=float(out.get("buckling_threshold", 0.9)),
                    steady_fraction=float(out.get("steady_fraction", 0.5)),
                    ramp=run.protocol == "ramp")
                run.result_recomputed = True
                self.notes.append(f"run {run.id}: no run_results row; summary recomputed "
                                  "from its samples")
        return run.result

    def inversion_error_mean(self, run_id: int) -> float | None:
        """NaN-ignoring mean of the run's inversion_error samples (E of Eq. S5)."""
        e = self.samples(run_id)["inversion_error"]
        e = e[np.isfinite(e)]
        return float(e.mean()) if e.size else None

    def omega_b_ramp(self, run_id: int) -> float | None:
        s = self.samples(run_id)
        ok = np.isfinite(s["omega"]) & np.isfinite(s["h_bar"])
        if ok.sum() < 2:
            return None
        return ramp_buckling_velocity(s["omega"][ok], s["h_bar"][ok])

    def record(self, run: RunInfo) -> dict:
        """The analysis record of a completed run (keys of shifts.summarize_groups)."""
        res = self.result_of(run) or {}
        sc = run.params.get("scales") or {}
        rec = {
            "run_id": run.id, "protocol": run.protocol, "omega": run.omega,
            "omega_bar": run.omega_bar, "wall_distance_ratio": run.wall_distance_ratio,
            "pitch_ratio": run.pitch_ratio, "radius_ratio": run.radius_ratio,
            "buckled": res.get("buckled"), "tau": res.get("tau"),
            "f_p_mean": res.get("f_p_mean"), "f_p_std": res.get("f_p_std"),
            "inversion_error_mean": self.inversion_error_mean(run.id),
            "omega_b_ramp": self.omega_b_ramp(run.id) if run.protocol == "ramp" else None,
            "duration": run.duration, "time_scale": sc.get("time"), "stopped": run.stopped,
            "force_scale": sc.get("force"),
        }
        return rec

    def records(self, runs: Iterable[RunInfo]) -> list[dict]:
        return [self.record(r) for r in runs if r.completed]

    # --------------------------------------------------------------------- missing
    def missing_runs(self, experiment_names: Iterable[str]) -> list[str]:
        """Messages for the groups each experiment plans that have fewer completed runs than
        planned, naming failed / interrupted / pending runs and their messages. Counts
        every non-archived run of each experiment (not de-duplicated across experiments)."""
        msgs = []
        for name in experiment_names:
            mine = self.runs([name], dedupe=False)
            for g in expected_groups(self.experiment_config(name)):
                rs = [r for r in mine if same_value(r.pitch_ratio, g["pitch_ratio"])
                      and same_value(r.radius_ratio, g["radius_ratio"])
                      and same_value(r.wall_distance_ratio, g["wall_distance_ratio"])]
                done = sum(r.completed for r in rs)
                if done >= g["n_runs"]:
                    continue
                bad = [r for r in rs if not r.completed]
                detail = "; ".join(f"run {r.id} (omega_bar={r.omega_bar:.4g}) {r.status}"
                                   + (f": {_first_line(r.message)}" if r.message else "")
                                   for r in bad[:5])
                if len(bad) > 5:
                    detail += f"; ... {len(bad) - 5} more"
                never = g["n_runs"] - len(rs)
                msgs.append(
                    f"{name}: D_bar={fmt_dbar(g['wall_distance_ratio'])}, "
                    f"lambda/l={g['pitch_ratio']:.4g}, r_h/l={g['radius_ratio']:.4g}: "
                    f"{done} of {g['n_runs']} runs completed"
                    + (f" ({never} never started)" if never > 0 else "")
                    + (f" [{detail}]" if detail else ""))
        return msgs


def open_report_data(db_url: str | None) -> ReportData:
    """ReportData on the resolved URL (--db > $HELIX_DB > default). Never creates a
    database: a missing SQLite file raises DatabaseMissing."""
    url = resolve_url(db_url)
    path = sqlite_path(url)
    if path is not None and not path.exists():
        raise DatabaseMissing(f"database file {path} does not exist (url {url})")
    return ReportData(make_engine(url, create=False))

"""What a figure reads from the results database, all through `Repository` and its typed
records (store/records.py): RunRecord (runs), RunSummary (run_results), GroupSummary
(group_results), sample arrays and snapshots. Nothing here simulates or recomputes a stored
result: a report only reads what `helix run` (and `helix groups --refresh`) stored. Units
are SI as stored (omega [rad/s], t [s], forces [N]); `*_bar` columns are normalized.

Which runs a figure uses is decided by experiment name (see `ReportData.pick_experiments`):
each figure has default names (e.g. 'fig5'), and falls back to the reduced variant
('fig5-reduced') when the full one is not in the database. Within the chosen experiments
only non-archived runs count; a run_key present in two chosen experiments is used once.

Per-group omega_b, C_tau, F_M are the stored group_results rows (`ReportData.groups`); when
they do not match the completed runs of the experiment (runs added since, a database from
before group_results) the figure says so as missing and names `helix groups --refresh`.
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np
from sqlalchemy.exc import OperationalError, ProgrammingError

from helix_cli.analysis.grouping import group_key
from helix_cli.analysis.groups import analysis_record, method_kind, stale_groups
from helix_cli.store.engine import make_engine, resolve_url, sqlite_path
from helix_cli.store.records import (GroupSummary, RunRecord, RunSummary, StabilityEvaluation,
                                     fmt_dbar)
from helix_cli.store.repository import Repository

__all__ = ["ReportData", "DatabaseMissing", "open_report_data", "fmt_dbar", "expected_groups"]


class DatabaseMissing(RuntimeError):
    """The database file does not exist or has no helix tables."""


def _first_line(message: str, limit: int = 200) -> str:
    """The first non-empty line of a stored run message (the runner stores tracebacks)."""
    line = next((x.strip() for x in message.splitlines() if x.strip()), "")
    return line if len(line) <= limit else line[:limit - 3] + "..."


def _float_or_none(v) -> float | None:
    return None if v is None else float(v)


def expected_groups(config: dict) -> list[dict]:
    """The (geometry, D_bar) groups an experiment's stored config plans, with the number of
    runs each should have: [{pitch_ratio, radius_ratio, wall_distance_ratio, n_runs}]."""
    groups: dict[tuple, dict] = {}
    for pt in (config or {}).get("points", []):
        p = pt.get("params") or {}
        rod, wall, proto = p.get("rod") or {}, p.get("wall"), p.get("protocol") or {}
        g = {"pitch_ratio": _float_or_none(rod.get("pitch_ratio")),
             "radius_ratio": _float_or_none(rod.get("radius_ratio")),
             "wall_distance_ratio": None if wall is None
             else _float_or_none(wall.get("distance_ratio")), "n_runs": 0}
        n = len(proto.get("omegas") or []) if proto.get("kind") == "buckling_time" else 1
        groups.setdefault(group_key(g), g)["n_runs"] += n
    return list(groups.values())


class ReportData:
    """Read-only access to a results database for the reports (caches what it reads)."""

    def __init__(self, repo: Repository):
        self.repo = repo
        self.notes: list[str] = []
        self._samples: dict[int, dict[str, np.ndarray]] = {}
        self._summaries: dict[int, RunSummary] = {}
        self._configs: dict[str, dict] | None = None

    @property
    def engine(self):
        return self.repo.engine

    # ------------------------------------------------------------------ experiments
    def experiments(self) -> dict[str, dict]:
        """Stored config of every experiment by name."""
        if self._configs is None:
            try:
                self._configs = self.repo.experiment_configs()
            except (OperationalError, ProgrammingError) as exc:
                raise DatabaseMissing(f"the database has no helix tables ({exc.orig})") from None
        return self._configs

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
        return self.experiments()[name]

    # ------------------------------------------------------------------------- runs
    def runs(self, experiment_names: Iterable[str], dedupe: bool = True) -> list[RunRecord]:
        """Non-archived runs of the experiments (any status), ordered by id. With dedupe a
        run_key present in several of the experiments is kept once: its completed row if
        there is one, else the first."""
        names = list(experiment_names)
        if not names:
            return []
        out = self.repo.run_records(names)
        want = [r.id for r in out if r.completed and r.id not in self._summaries]
        self._summaries.update(self.repo.summaries(want))
        if not dedupe:
            return out
        best: dict[str, RunRecord] = {}
        for r in out:
            b = best.get(r.run_key)
            if b is None or (r.completed and not b.completed):
                best[r.run_key] = r
        keep = {r.id for r in best.values()}
        return [r for r in out if r.id in keep]

    def summary(self, run: RunRecord) -> RunSummary | None:
        """The stored run_results of a run (None if it has none)."""
        if run.id not in self._summaries and run.completed:
            self._summaries.update(self.repo.summaries([run.id]))
        return self._summaries.get(run.id)

    def unsummarized(self, runs: Iterable[RunRecord]) -> list[str]:
        """Missing-messages for completed runs without a run_results row."""
        bad = [r for r in runs if r.completed and self.summary(r) is None]
        return [f"{r.label()}: completed but has no run_results row (`helix groups "
                f"--refresh -e {r.experiment}` computes it from the samples)" for r in bad]

    def records(self, runs: Iterable[RunRecord]) -> list[dict]:
        """`analysis.groups.analysis_record` of the completed runs (stored summaries)."""
        return [analysis_record(r, self.summary(r)) for r in runs if r.completed]

    # ---------------------------------------------------------------------- groups
    def groups(self, experiment_names: Iterable[str]
               ) -> tuple[list[GroupSummary], list[str]]:
        """Stored group summaries of the experiments (a group key present in several of
        them is taken from the first; stability rows and the others are different groups,
        analysis.groups.method_kind) and missing-messages for experiments whose
        group_results do not match their completed runs."""
        out: dict[tuple, GroupSummary] = {}
        missing = []
        for name in experiment_names:
            stored = self.repo.group_summaries(name)
            why = stale_groups(stored, self.runs([name], dedupe=False))
            if why:
                missing.append(f"group_results of '{name}' are out of date ("
                               + "; ".join(why[:3]) + (f"; ... {len(why) - 3} more" if
                                                       len(why) > 3 else "")
                               + f"): run `helix groups --refresh -e {name}`")
                continue
            for g in stored:
                k = group_key(g) + (method_kind(g),)
                if k not in out:
                    out[k] = g
                elif out[k].omega_b != g.omega_b:
                    self.notes.append(
                        f"D_bar = {fmt_dbar(g.wall_distance_ratio)}, lambda/l = "
                        f"{g.pitch_ratio}, r_h/l = {g.radius_ratio}: in '{out[k].experiment}' "
                        f"and '{name}' with different omega_b ({out[k].omega_b} vs "
                        f"{g.omega_b}); '{out[k].experiment}' is used")
        return list(out.values()), missing

    # ------------------------------------------------------------ stability results
    def stability_results(self, run_id: int, with_mode: bool = False
                          ) -> list[StabilityEvaluation]:
        """The evaluated omegas of a stability run, by omega (Repository.stability_results)."""
        return self.repo.stability_results(run_id, with_mode=with_mode)

    # ---------------------------------------------------------------------- samples
    def samples(self, run_id: int) -> dict[str, np.ndarray]:
        """Sample columns of a run as float arrays (NULL -> NaN), ordered by t."""
        if run_id not in self._samples:
            self._samples[run_id] = self.repo.sample_arrays(run_id)
        return self._samples[run_id]

    def snapshot_times(self, run_id: int) -> list[tuple[int, float, float]]:
        """(snapshot id, t [s], t_bar) of a run, ordered by t."""
        return self.repo.snapshot_times(run_id)

    def snapshot(self, snapshot_id: int) -> dict[str, Any]:
        """One snapshot, arrays decoded (Repository.snapshot)."""
        return self.repo.snapshot(snapshot_id)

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

    # --------------------------------------------------------------------- missing
    def missing_runs(self, experiment_names: Iterable[str]) -> list[str]:
        """Messages for the groups each experiment plans that have fewer completed runs than
        planned, naming failed / interrupted / pending runs and their messages. Counts
        every non-archived run of each experiment (not de-duplicated across experiments)."""
        msgs = []
        for name in experiment_names:
            mine = self.runs([name], dedupe=False)
            for g in expected_groups(self.experiment_config(name)):
                rs = [r for r in mine if group_key(r) == group_key(g)]
                done = sum(r.completed for r in rs)
                if done >= g["n_runs"]:
                    continue
                bad = [r for r in rs if not r.completed]
                detail = "; ".join(f"run {r.id} ("
                                   + ("stability" if r.omega_bar is None
                                      else f"omega_bar={r.omega_bar:.4g}") + f") {r.status}"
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
    return ReportData(Repository(make_engine(url, create=False)))


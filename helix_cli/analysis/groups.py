"""Per-group derived results of an experiment, computed here and stored in `group_results`
through `Repository` (the report only reads them).

`refresh_groups(repo, experiment)`: the completed, non-archived runs of the experiment
(their stored run_results; a completed run without one first gets it from its samples by
`run_summary.summarize_record`, stored) -> `analysis_record` -> `shifts.summarize_groups`
(the one omega_b-per-group computation: Eq. S6 by `fit_near_threshold`, else the ramp
threshold, else the bracket) -> `group_row` -> `Repository.replace_group_results` (the
experiment's rows replaced as a whole, in one transaction). The runner calls it after every
`helix run`, `helix groups --refresh` on demand.

`stale_groups(stored, runs)` says when stored rows no longer match the completed runs (the
report then asks for `helix groups --refresh` instead of drawing stale numbers).

`protocol.kind: stability` runs are not pooled with the others: each completed one is a group
row of its own with omega_b_method = 'stability' (analysis/stability.py), next to the row of
the simulation runs of the same geometry and D_bar if there are any; `method_kind` tells the
two kinds of rows (and runs) apart.
"""

from __future__ import annotations

from typing import Callable, Iterable

from helix_cli.analysis.grouping import group_key, group_runs
from helix_cli.analysis.richardson import refinement_level, refresh_richardson
from helix_cli.analysis.run_summary import summarize_record
from helix_cli.analysis.shifts import GroupAnalysis, summarize_groups
from helix_cli.analysis.stability import STABILITY_METHOD, stability_group_rows
from helix_cli.store.records import GroupSummary, RunRecord, RunSummary, fmt_dbar

__all__ = ["analysis_record", "group_row", "refresh_groups", "refresh_groups_after_run",
           "stale_groups", "ensure_summaries", "method_kind"]


def method_kind(x) -> str:
    """'stability' for a stability run (RunRecord, dict record) or a group row of one
    (GroupSummary, row dict: omega_b_method 'stability'), else 'tau' (the simulation runs:
    Eq. S6 fit, ramp or bracket)."""
    get = x.get if isinstance(x, dict) else (lambda k: getattr(x, k, None))
    if get("protocol") == STABILITY_METHOD or get("omega_b_method") == STABILITY_METHOD:
        return STABILITY_METHOD
    return "tau"


def analysis_record(run: RunRecord, summary: RunSummary | None) -> dict:
    """The record `shifts.summarize_groups` takes, from a run and its stored summary.

    omega [rad/s], tau [s], f_p_mean / f_p_std [N] and inversion_error_mean (steady window)
    are the stored run_results values; omega_b_ramp the stored ramp threshold (ramp runs);
    duration [s] the planned one; time_scale [s] and force_scale [N] from run.scales.
    """
    s = summary
    return {
        "run_id": run.id, "protocol": run.protocol, "omega": run.omega,
        "omega_bar": run.omega_bar, "wall_distance_ratio": run.wall_distance_ratio,
        "pitch_ratio": run.pitch_ratio, "radius_ratio": run.radius_ratio,
        "buckled": None if s is None else s.buckled, "tau": None if s is None else s.tau,
        "f_p_mean": None if s is None else s.f_p_mean,
        "f_p_std": None if s is None else s.f_p_std,
        "inversion_error_mean": None if s is None else s.inversion_error_mean,
        "omega_b_ramp": s.omega_b_ramp if (s is not None and run.protocol == "ramp") else None,
        "duration": run.duration, "stopped": run.stopped,
        "time_scale": run.scales.time, "force_scale": run.scales.force,
    }


def _bar(value: float | None, scale: float | None, power: int = 1) -> float | None:
    if value is None or scale is None:
        return None
    return value * scale if power == 1 else value / scale


def group_row(g: GroupAnalysis) -> dict:
    """Columns of `group_results` for one group (omega_bar = omega T, F_bar = F / F_s with
    the group's common time_scale T [s] and force_scale F_s [N])."""
    T, Fs = g.time_scale, g.force_scale
    return dict(
        pitch_ratio=g.pitch_ratio, radius_ratio=g.radius_ratio,
        wall_distance_ratio=g.wall_distance_ratio, n_runs=g.n_runs,
        run_ids=[int(i) for i in g.run_ids if i is not None],
        omega_b=g.omega_b, omega_b_ci95=g.omega_b_ci95, omega_b_sigma=g.omega_b_sigma,
        omega_b_method=g.omega_b_method, omega_bar_b=_bar(g.omega_b, T),
        omega_bar_b_ci95=_bar(g.omega_b_ci95, T), C_tau=g.C_tau, C_tau_ci95=g.C_tau_ci95,
        n_fit=g.n_fit, F_M=g.F_M, F_M_sigma=g.F_M_sigma, F_M_bar=_bar(g.F_M, Fs, -1),
        F_M_omega=g.F_M_omega, F_M_omega_bar=_bar(g.F_M_omega, T), F_M_method=g.F_M_method,
        F_M_extrapolated=g.F_M_extrapolated, inversion_error_mean=g.inversion_error_mean,
        flags=list(g.flags))


def ensure_summaries(repo, runs: Iterable[RunRecord]) -> dict[int, RunSummary]:
    """Stored summaries of the completed runs; a completed run without a run_results row
    gets one now (from its samples, `run_summary.summarize_record`, stored)."""
    done = [r for r in runs if r.completed]
    have = repo.summaries([r.id for r in done])
    for r in done:
        if r.id not in have:
            samples = repo.sample_arrays(r.id)
            if samples["t"].size:
                repo.save_result(r.id, summarize_record(samples, r))
    missing = [r.id for r in done if r.id not in have]
    if missing:
        have.update(repo.summaries(missing))
    return have


def refresh_groups(repo, experiment: str) -> list[GroupSummary]:
    """Recompute the group summaries of one experiment from its completed runs, replace its
    group_results rows, and return them as stored. KeyError: no such experiment."""
    if repo.get_experiment(experiment) is None:
        raise KeyError(f"no experiment named {experiment!r}")
    runs = [r for r in repo.run_records(experiment) if r.completed]
    summaries = ensure_summaries(repo, runs)
    refresh_richardson(repo, experiment)
    runs = [r for r in runs if not refinement_level(r)]  # numerics.richardson's finer levels
    stab = [r for r in runs if method_kind(r) == STABILITY_METHOD]
    records = [analysis_record(r, summaries.get(r.id)) for r in runs
               if method_kind(r) != STABILITY_METHOD]
    groups = summarize_groups(records) if records else []
    evals = {r.id: repo.stability_results(r.id) for r in stab}
    repo.replace_group_results(experiment, [group_row(g) for g in groups]
                               + stability_group_rows(stab, summaries, evals))
    return repo.group_summaries(experiment)


def refresh_groups_after_run(repo, experiment: str, log: Callable[[str], None],
                             ran: bool = True) -> None:
    """`refresh_groups` for the runner: derived data, so a failure is logged (the runs keep
    their status) instead of raised. ran=False (this invocation computed nothing): the rows
    are rewritten only if they no longer match the completed runs (a no-op rerun writes
    nothing)."""
    try:
        if not ran and not stale_groups(repo.group_summaries(experiment),
                                        repo.run_records(experiment)):
            return
        groups = refresh_groups(repo, experiment)
    except Exception as exc:  # noqa: BLE001 - derived data: report, keep the runs' status
        log(f"warning: group_results of '{experiment}' not updated: {exc}")
        return
    log(f"group_results: {len(groups)} group(s) of '{experiment}' recomputed "
        "(`helix groups` shows them)")


def stale_groups(stored: list[GroupSummary], runs: Iterable[RunRecord]) -> list[str]:
    """Why the stored group rows of one experiment do not match its completed runs (empty
    when they do): a group without a row, a row without runs, other run ids."""
    now = {k + (method_kind(v[0]),): sorted(r.id for r in v)
           for kind in ("tau", STABILITY_METHOD)
           for k, v in group_runs(r for r in runs
                                  if r.completed and not refinement_level(r)
                                  and method_kind(r) == kind).items()}
    have: dict[tuple, list] = {}
    for g in stored:
        k = group_key(g) + (method_kind(g),)
        have[k] = sorted(have.get(k, []) + list(g.run_ids))
    msgs = []
    for k in list(now) + [k for k in have if k not in now]:
        if now.get(k) != have.get(k):
            where = (f"lambda/l = {k[0]}, r_h/l = {k[1]}, D_bar = {fmt_dbar(k[2])}"
                     + (" (stability)" if k[3] == STABILITY_METHOD else ""))
            msgs.append(f"{where}: stored runs {have.get(k, [])}, completed runs "
                        f"{now.get(k, [])}")
    return msgs

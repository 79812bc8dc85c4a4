"""Per-group derived quantities into the database (`group_results`), so that omega_b, C_tau
and F_M of every group can be read with plain SQL without running `helix report`.

The numbers are the ones the figures use: the same run records (ReportData) and the same
`summarize_groups`. Rows of an experiment are derived data: they are replaced as a whole,
in one transaction, each time they are recomputed (after every `helix run`, or by
`helix groups --refresh`).
"""

from __future__ import annotations

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from helix_cli.analysis.shifts import GroupSummary, summarize_groups
from helix_cli.report.data import ReportData
from helix_cli.store.models import Experiment, GroupResult


def _bar(value: float | None, scale: float | None, power: int = 1) -> float | None:
    if value is None or scale is None:
        return None
    return value * scale if power == 1 else value / scale


def group_row(g: GroupSummary) -> dict:
    """Columns of `group_results` for one summary (omega_bar = omega T, F_bar = F / F_s)."""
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


def store_group_results(data: ReportData, experiment: str) -> list[GroupSummary]:
    """Recompute the group summaries of one experiment from its completed runs and replace
    its `group_results` rows. Returns the summaries (empty if nothing is completed)."""
    runs = [r for r in data.runs([experiment]) if r.completed]
    groups = summarize_groups(data.records(runs)) if runs else []
    with Session(data.engine) as s, s.begin():
        exp_id = s.execute(select(Experiment.id).where(Experiment.name == experiment)).scalar()
        if exp_id is None:
            raise KeyError(f"no experiment named {experiment!r}")
        s.execute(delete(GroupResult).where(GroupResult.experiment_id == exp_id))
        for g in groups:
            s.add(GroupResult(experiment_id=exp_id, **group_row(g)))
    return groups

"""Typed, frozen read records of the results database (what `Repository` hands to analysis
and report; the ORM rows of store/models.py never leave the store).

Units are SI as stored (omega [rad/s], t [s], forces [N]); `*_bar` are normalized (Eqs.
21-23); ratios (D_bar = D/l, lambda/l, r_h/l) are pure numbers, None D_bar = no wall.

  RunRecord      one row of `runs` with its experiment name and its `Scales`
  RunSummary     one row of `run_results` (helix_cli.analysis.run_summary.summarize)
  PostBuckling   its run_results.extra['postbuckling'] (analysis/postbuckling.py)
  GroupSummary   one row of `group_results` (helix_cli.analysis.groups.refresh_groups)
  StabilityEvaluation  one row of `stability_results` (one evaluated omega of a stability run)
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field, fields

from helix_cli.scales import Scales

__all__ = ["RunRecord", "RunSummary", "PostBuckling", "GroupSummary", "StabilityEvaluation",
           "fmt_dbar"]


def fmt_dbar(d: float | None) -> str:
    """'inf' for no wall, else the D_bar value (4 significant digits)."""
    return "inf" if d is None else f"{d:.4g}"


@dataclass(frozen=True, eq=False)
class RunRecord:
    """One run (one attempt at one run_key).

    params: the stored `runs.params` JSON (read it through the properties where there is one;
    do not mutate it). scales: Scales.from_params(params). status: pending | running |
    completed | failed | interrupted. stopped: how the solver ended (duration |
    h_bar_threshold | wall_contact | None). protocol: constant | ramp | buckling_time.
    """

    id: int
    experiment: str
    run_key: str
    attempt: int
    archived: bool
    status: str
    stopped: str | None
    message: str | None
    protocol: str | None
    coords: dict
    point_index: int | None
    sub_index: int | None
    wall_distance_ratio: float | None
    pitch_ratio: float | None
    radius_ratio: float | None
    omega: float | None           # rad/s (the constant / first omega of the protocol)
    omega_bar: float | None
    n_nodes: int | None
    n_samples: int | None
    t_end: float | None           # s, last simulated time
    wall_seconds: float | None
    params: dict = field(repr=False)
    scales: Scales = field(repr=False)

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def duration(self) -> float | None:
        """Planned duration of the protocol [s]."""
        d = (self.params.get("protocol") or {}).get("duration")
        return None if d is None else float(d)

    @property
    def wall(self) -> dict | None:
        """The stored wall block (distance [m], distance_ratio, point, normal) or None."""
        return self.params.get("wall")

    @property
    def buckling_threshold(self) -> float:
        """output.buckling_threshold of the run (h_bar at or below it = buckled)."""
        return float(self.params["output"]["buckling_threshold"])

    @property
    def steady_fraction(self) -> float:
        """output.steady_fraction of the run (the steady window's share of the run)."""
        return float(self.params["output"]["steady_fraction"])

    def label(self) -> str:
        parts = [f"run {self.id}", f"D_bar={fmt_dbar(self.wall_distance_ratio)}"]
        if self.omega_bar is not None:
            parts.append(f"omega_bar={self.omega_bar:.4g}")
        if self.pitch_ratio is not None:
            parts.append(f"lambda/l={self.pitch_ratio:.4g}")
        if self.radius_ratio is not None:
            parts.append(f"r_h/l={self.radius_ratio:.4g}")
        return ", ".join(parts)


@dataclass(frozen=True)
class PostBuckling:
    """The suspended height after buckling and the contact events of one run
    (helix_cli.analysis.postbuckling, whose module doc defines every field): the window
    [t_start, t_end] [s] (t_bar_*), h_bar statistics over it, the dominant period [s] of
    h_bar (period_bar; None if h_bar is constant) with the share of the variance in its peak
    and the clamp's rotation period [s]; contact events starting in the window (self, wall),
    self-contact events over the whole run, and the share of the window in contact."""

    t_start: float
    t_end: float
    t_bar_start: float | None
    t_bar_end: float | None
    n_samples: int
    h_bar_mean: float
    h_bar_std: float
    h_bar_min: float
    h_bar_max: float
    h_bar_p05: float
    h_bar_p95: float
    in_band_fraction: float
    period: float | None
    period_bar: float | None
    period_power_fraction: float | None
    rotation_period: float | None
    self_contact_events: int
    self_contact_events_total: int
    self_contact_fraction: float
    wall_contact_events: int
    wall_contact_fraction: float


@dataclass(frozen=True)
class RunSummary:
    """The `run_results` row of a run (docs/analysis.md, analysis/run_summary.py).

    buckled: min h_bar <= buckling_threshold, or stopped on wall contact; tau [s] / tau_bar:
    first time h_bar <= threshold (the contact time when tau_source == 'wall_contact').
    Steady window [steady_t_start, steady_t_end] [s]: the last steady_fraction of the
    pre-buckling stretch; *_mean / *_std are time-weighted over it (inversion_error_mean
    too: the mean E of Eq. S5 over the steady window). f_p_max, h_bar_min: whole run.
    omega_b_ramp [rad/s]: ramp runs only. first_wall_contact_t [s] / _t_bar: the first
    sample with a wall contact force (with the contact model off: the time the run stopped at
    wall contact), first_self_contact_t [s] / _t_bar: the first with a self-contact force;
    None = no contact (or stored before schema 5). extra: the remaining summary keys (JSON).
    A `protocol.kind: stability` run has no samples: n_samples 0, buckled False, and
    omega_b_stability [rad/s] (Brent root of the growth rate), omega_b_stability_err [rad/s]
    (half the final bracket) and their normalized omega_bar_b_stability[_err] (None for
    simulation runs and rows stored before schema 6).
    """

    run_id: int
    n_samples: int
    t_end: float | None
    buckling_threshold: float
    steady_fraction: float
    buckled: bool
    tau: float | None
    tau_bar: float | None
    steady_t_start: float | None
    steady_t_end: float | None
    n_steady: int
    f_p_mean: float | None
    f_p_std: float | None
    f_p_bar_mean: float | None
    f_p_bar_std: float | None
    h_bar_mean: float | None
    h_bar_std: float | None
    f_p_max: float | None
    f_p_bar_max: float | None
    h_bar_min: float | None
    h_bar_final: float | None
    inversion_error_mean: float | None
    f_r_mean: float | None
    torque_mean: float | None
    omega_b_ramp: float | None
    first_wall_contact_t: float | None = None
    first_wall_contact_t_bar: float | None = None
    first_self_contact_t: float | None = None
    first_self_contact_t_bar: float | None = None
    omega_b_stability: float | None = None
    omega_b_stability_err: float | None = None
    omega_bar_b_stability: float | None = None
    omega_bar_b_stability_err: float | None = None
    extra: dict = field(default_factory=dict, compare=False, repr=False)
    computed_at: _dt.datetime | None = field(default=None, compare=False)

    @property
    def postbuckling(self) -> PostBuckling | None:
        """The statistics after buckling (None: not buckled, too short after buckling, or
        stored before they existed)."""
        d = (self.extra or {}).get("postbuckling")
        return None if not d else PostBuckling(**d)

    @property
    def wall_contact(self) -> bool:
        """Whether the rod touched the wall (a wall contact force, or stopped at contact)."""
        return self.first_wall_contact_t is not None

    @property
    def self_contact(self) -> bool:
        """Whether the rod touched itself (a self-contact force in some sample)."""
        return self.first_self_contact_t is not None

    @property
    def tau_source(self) -> str | None:
        """'h_bar' | 'wall_contact' | None (not buckled, or stored before it existed)."""
        return (self.extra or {}).get("tau_source")

    @classmethod
    def columns(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True, eq=False)
class GroupSummary:
    """The `group_results` row of one group of runs of one experiment (same lambda/l, r_h/l
    and D_bar by `analysis.groups.group_key`).

    omega_b [rad/s] by omega_b_method ('fit' = Eq. S6 by `fit_near_threshold`, 'ramp',
    'bracket', 'contact-limited' or None), omega_b_ci95 its 95% half-width, omega_b_sigma
    the uncertainty used for the shifts; C_tau [rad]; n_fit runs in the fit. F_M [N] at
    F_M_omega [rad/s] (F_M_method 'last_below' | 'extrapolate'); F_M_extrapolated the other
    definition. inversion_error_mean: mean over the group's runs of their stored
    run_results.inversion_error_mean. *_bar: normalized with the group's Scales.
    scales: the Scales of the group's runs (read from their params; None when they differ).
    """

    id: int
    experiment: str
    pitch_ratio: float | None
    radius_ratio: float | None
    wall_distance_ratio: float | None
    n_runs: int
    run_ids: tuple[int, ...]
    omega_b: float | None
    omega_b_ci95: float | None
    omega_b_sigma: float | None
    omega_b_method: str | None
    omega_bar_b: float | None
    omega_bar_b_ci95: float | None
    C_tau: float | None
    C_tau_ci95: float | None
    n_fit: int
    F_M: float | None
    F_M_sigma: float | None
    F_M_bar: float | None
    F_M_omega: float | None
    F_M_omega_bar: float | None
    F_M_method: str | None
    F_M_extrapolated: float | None
    inversion_error_mean: float | None
    flags: tuple[str, ...]
    computed_at: _dt.datetime | None
    scales: Scales | None = field(default=None, repr=False)

    @property
    def key(self) -> tuple:
        return (self.pitch_ratio, self.radius_ratio, self.wall_distance_ratio)

    @property
    def time_scale(self) -> float | None:
        """mu l^4 / EI [s] of the group's runs (None if unknown)."""
        return None if self.scales is None else self.scales.time

    @property
    def force_scale(self) -> float | None:
        """EI / l^2 [N] of the group's runs (None if unknown)."""
        return None if self.scales is None else self.scales.force

    def tau_model(self, omega):
        """Eq. S6 with the stored fit: C_tau / (omega - omega_b) [s]; omega [rad/s]."""
        import numpy as np
        return self.C_tau / (np.asarray(omega, dtype=float) - self.omega_b)


@dataclass(frozen=True, eq=False)
class StabilityEvaluation:
    """One evaluated omega of a stability run (a `stability_results` row; columns in
    store/models.py StabilityResultRow).

    omega [rad/s], sigma [1/s] = ln |mu_1| / span, *_bar normalized (omega mu l^4/EI,
    sigma mu l^4/EI); multipliers: complex, by decreasing modulus; mode: the complex (N, 3)
    position part of the leading mode (x / l) or None (loaded only on request). `growth_rate`
    is sigma: the record can stand in for a helix_cli.stability StabilityPoint in a resumed
    search (helix_cli.stability.search.critical_omega's `known`)."""

    id: int
    run_id: int
    omega: float
    omega_bar: float
    sigma: float
    sigma_bar: float
    multipliers: tuple[complex, ...]
    span: float | None
    products: int | None
    evaluations: int | None
    transient_periods: int | None
    orbit_residual: float | None
    orbit_converged: bool | None
    n_nodes: int | None
    wall_seconds: float | None
    computed_in_run_id: int | None
    mode: object = field(default=None, repr=False)

    @property
    def growth_rate(self) -> float:
        """sigma [1/s]."""
        return self.sigma

    @property
    def reused(self) -> bool:
        """Computed by an earlier (interrupted) attempt and taken over by this one."""
        return self.computed_in_run_id is not None and self.computed_in_run_id != self.run_id

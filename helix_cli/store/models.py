"""SQLAlchemy 2.x ORM tables of the results database (docs/database.md).

Units are SI unless the column name ends in `_bar` (normalized, Eqs. 21-23). Portable types
only (Integer, Float, String, Text, Boolean, DateTime, JSON, LargeBinary) so PostgreSQL
works as well as SQLite. Snapshot arrays are stored as `.npy` bytes (numpy.save format).
"""

from __future__ import annotations

import datetime as _dt

from sqlalchemy import (JSON, Boolean, DateTime, Float, ForeignKey, Index, Integer,
                        LargeBinary, String, Text, UniqueConstraint)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

# The schema's history is the Alembic revisions in helix_cli/store/migrations/versions/
# (0001 the first schema, 0002 group_results, 0003 unique (run_id, step) and per-run
# provenance, 0004 the contact observables of samples, 0005 the per-node contact force of
# snapshots and the first contact times of run_results, 0006 stability_results and the
# stability omega_b of run_results); SCHEMA_VERSION is the number of the newest one, also kept
# in helix_meta.
SCHEMA_VERSION = 6
RUN_STATUSES = ("pending", "running", "completed", "failed", "interrupted")
# run_results.extra holds exactly these keys of a run summary (analysis/run_summary.py):
# the source of tau (h_bar | wall_contact), the time of wall contact [s] and the statistics
# after buckling (a dict, analysis/postbuckling.py; store.records.PostBuckling), and the
# Richardson estimate of the run's convergence set (a dict, analysis/richardson.py).
RUN_RESULT_EXTRA_KEYS = ("tau_source", "wall_contact_t", "postbuckling", "richardson")


def utcnow() -> _dt.datetime:
    return _dt.datetime.now(_dt.timezone.utc).replace(tzinfo=None)


class Base(DeclarativeBase):
    type_annotation_map = {dict: JSON, list: JSON}


class Experiment(Base):
    __tablename__ = "experiments"
    __table_args__ = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True, nullable=False)
    description: Mapped[str | None] = mapped_column(Text)
    config: Mapped[dict] = mapped_column(JSON, nullable=False)
    warnings: Mapped[list | None] = mapped_column(JSON)
    source_path: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[_dt.datetime] = mapped_column(DateTime, default=utcnow)
    updated_at: Mapped[_dt.datetime | None] = mapped_column(DateTime)
    helix_version: Mapped[str | None] = mapped_column(String(40))
    git_commit: Mapped[str | None] = mapped_column(String(64))

    runs: Mapped[list["Run"]] = relationship(back_populates="experiment",
                                             cascade="all, delete-orphan")


class Run(Base):
    """One attempt at one run_key. A retried or forced point gets a new row; the old row
    is kept with archived = true (at most one non-archived row per experiment and key)."""

    __tablename__ = "runs"
    __table_args__ = (
        UniqueConstraint("experiment_id", "run_key", "attempt", name="uq_runs_key_attempt"),
        Index("ix_runs_experiment_status", "experiment_id", "status"),
        Index("ix_runs_run_key", "run_key"),
        {"sqlite_autoincrement": True},  # ids of deleted runs are never reused
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), nullable=False)
    run_key: Mapped[str] = mapped_column(String(64), nullable=False)
    attempt: Mapped[int] = mapped_column(Integer, default=1, nullable=False)
    archived: Mapped[bool] = mapped_column(Boolean, default=False, nullable=False)
    point_index: Mapped[int | None] = mapped_column(Integer)
    sub_index: Mapped[int | None] = mapped_column(Integer)
    params: Mapped[dict] = mapped_column(JSON, nullable=False)
    coords: Mapped[dict | None] = mapped_column(JSON)
    protocol_kind: Mapped[str | None] = mapped_column(String(20))
    omega: Mapped[float | None] = mapped_column(Float)
    omega_bar: Mapped[float | None] = mapped_column(Float)
    wall_distance_ratio: Mapped[float | None] = mapped_column(Float)
    pitch_ratio: Mapped[float | None] = mapped_column(Float)
    radius_ratio: Mapped[float | None] = mapped_column(Float)
    status: Mapped[str] = mapped_column(String(12), default="pending", nullable=False)
    created_at: Mapped[_dt.datetime] = mapped_column(DateTime, default=utcnow)
    started_at: Mapped[_dt.datetime | None] = mapped_column(DateTime)
    finished_at: Mapped[_dt.datetime | None] = mapped_column(DateTime)
    heartbeat_at: Mapped[_dt.datetime | None] = mapped_column(DateTime)
    wall_seconds: Mapped[float | None] = mapped_column(Float)
    n_steps: Mapped[int | None] = mapped_column(Integer)
    n_nodes: Mapped[int | None] = mapped_column(Integer)
    dt: Mapped[float | None] = mapped_column(Float)
    t_end: Mapped[float | None] = mapped_column(Float)
    h0: Mapped[float | None] = mapped_column(Float)
    stopped: Mapped[str | None] = mapped_column(String(20))
    n_samples: Mapped[int | None] = mapped_column(Integer)
    message: Mapped[str | None] = mapped_column(Text)
    host: Mapped[str | None] = mapped_column(String(255))
    pid: Mapped[int | None] = mapped_column(Integer)
    worker: Mapped[str | None] = mapped_column(String(255))
    # provenance of the process that planned the run (helix_cli.store.provenance), 0003
    helix_version: Mapped[str | None] = mapped_column(String(40))
    git_commit: Mapped[str | None] = mapped_column(String(64))
    git_dirty: Mapped[bool | None] = mapped_column(Boolean)
    python_version: Mapped[str | None] = mapped_column(String(40))
    provenance: Mapped[dict | None] = mapped_column(JSON)

    experiment: Mapped[Experiment] = relationship(back_populates="runs")
    result: Mapped["RunResult | None"] = relationship(back_populates="run",
                                                      cascade="all, delete-orphan",
                                                      uselist=False)


class SampleRow(Base):
    """Scalar observables at one instant (helix_cli.simulation.Sample)."""

    __tablename__ = "samples"
    __table_args__ = (Index("ix_samples_run_t", "run_id", "t"),
                      Index("uq_samples_run_step", "run_id", "step", unique=True))

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"),
                                        nullable=False)
    step: Mapped[int] = mapped_column(Integer, nullable=False)
    t: Mapped[float] = mapped_column(Float, nullable=False)
    t_bar: Mapped[float] = mapped_column(Float, nullable=False)
    omega: Mapped[float] = mapped_column(Float)
    omega_bar: Mapped[float] = mapped_column(Float)
    h: Mapped[float | None] = mapped_column(Float)
    h_bar: Mapped[float | None] = mapped_column(Float)
    f_p: Mapped[float | None] = mapped_column(Float)
    f_p_bar: Mapped[float | None] = mapped_column(Float)
    torque: Mapped[float | None] = mapped_column(Float)
    torque_bar: Mapped[float | None] = mapped_column(Float)
    stretch_strain: Mapped[float | None] = mapped_column(Float)
    bend_strain: Mapped[float | None] = mapped_column(Float)
    twist_strain: Mapped[float | None] = mapped_column(Float)
    inversion_error: Mapped[float | None] = mapped_column(Float)
    f_r: Mapped[float | None] = mapped_column(Float)
    f_r_bar: Mapped[float | None] = mapped_column(Float)
    # contact (issue 13; NULL without a wall / with the contact model off)
    wall_gap: Mapped[float | None] = mapped_column(Float)
    contact_force: Mapped[float | None] = mapped_column(Float)
    self_gap: Mapped[float | None] = mapped_column(Float)
    self_contact_force: Mapped[float | None] = mapped_column(Float)


class SnapshotRow(Base):
    """Rod state at one instant; arrays as .npy bytes (np.load(io.BytesIO(blob)))."""

    __tablename__ = "snapshots"
    __table_args__ = (Index("ix_snapshots_run_t", "run_id", "t"),
                      Index("uq_snapshots_run_step", "run_id", "step", unique=True))

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"),
                                        nullable=False)
    step: Mapped[int] = mapped_column(Integer, nullable=False)
    t: Mapped[float] = mapped_column(Float, nullable=False)
    t_bar: Mapped[float] = mapped_column(Float, nullable=False)
    n_nodes: Mapped[int] = mapped_column(Integer, nullable=False)
    positions: Mapped[bytes] = mapped_column(LargeBinary, nullable=False)
    theta: Mapped[bytes] = mapped_column(LargeBinary, nullable=False)
    fluid_force: Mapped[bytes] = mapped_column(LargeBinary, nullable=False)
    stretch_strain: Mapped[bytes | None] = mapped_column(LargeBinary)
    bend_strain: Mapped[bytes | None] = mapped_column(LargeBinary)
    twist_strain: Mapped[bytes | None] = mapped_column(LargeBinary)
    # (N, 3) [N] contact force on each node, wall + self (0005; NULL with contact off)
    contact_force: Mapped[bytes | None] = mapped_column(LargeBinary)


class RunResult(Base):
    """Per-run derived quantities (helix_cli.analysis.run_summary)."""

    __tablename__ = "run_results"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"),
                                        primary_key=True)
    n_samples: Mapped[int] = mapped_column(Integer, nullable=False)
    t_end: Mapped[float | None] = mapped_column(Float)
    buckling_threshold: Mapped[float] = mapped_column(Float, nullable=False)
    buckled: Mapped[bool] = mapped_column(Boolean, nullable=False)
    tau: Mapped[float | None] = mapped_column(Float)
    tau_bar: Mapped[float | None] = mapped_column(Float)
    steady_fraction: Mapped[float] = mapped_column(Float, nullable=False)
    steady_t_start: Mapped[float | None] = mapped_column(Float)
    steady_t_end: Mapped[float | None] = mapped_column(Float)
    n_steady: Mapped[int] = mapped_column(Integer, nullable=False)
    f_p_mean: Mapped[float | None] = mapped_column(Float)
    f_p_std: Mapped[float | None] = mapped_column(Float)
    f_p_bar_mean: Mapped[float | None] = mapped_column(Float)
    f_p_bar_std: Mapped[float | None] = mapped_column(Float)
    h_bar_mean: Mapped[float | None] = mapped_column(Float)
    h_bar_std: Mapped[float | None] = mapped_column(Float)
    f_p_max: Mapped[float | None] = mapped_column(Float)
    f_p_bar_max: Mapped[float | None] = mapped_column(Float)
    h_bar_min: Mapped[float | None] = mapped_column(Float)
    h_bar_final: Mapped[float | None] = mapped_column(Float)
    inversion_error_mean: Mapped[float | None] = mapped_column(Float)
    f_r_mean: Mapped[float | None] = mapped_column(Float)
    torque_mean: Mapped[float | None] = mapped_column(Float)
    omega_b_ramp: Mapped[float | None] = mapped_column(Float)
    # first sample with a contact force (0005; NULL = none): wall [s] and t_bar, self [s], t_bar
    first_wall_contact_t: Mapped[float | None] = mapped_column(Float)
    first_wall_contact_t_bar: Mapped[float | None] = mapped_column(Float)
    first_self_contact_t: Mapped[float | None] = mapped_column(Float)
    first_self_contact_t_bar: Mapped[float | None] = mapped_column(Float)
    # protocol.kind 'stability' (0006; NULL for simulation runs): omega_b [rad/s] of the
    # Brent search, its uncertainty (half the final bracket) [rad/s] and both normalized
    omega_b_stability: Mapped[float | None] = mapped_column(Float)
    omega_b_stability_err: Mapped[float | None] = mapped_column(Float)
    omega_bar_b_stability: Mapped[float | None] = mapped_column(Float)
    omega_bar_b_stability_err: Mapped[float | None] = mapped_column(Float)
    extra: Mapped[dict | None] = mapped_column(JSON)
    computed_at: Mapped[_dt.datetime] = mapped_column(DateTime, default=utcnow)

    run: Mapped[Run] = relationship(back_populates="result")


class StabilityResultRow(Base):
    """One evaluated omega of a `protocol.kind: stability` run (helix_cli.stability: the
    periodic orbit at constant omega and its leading Floquet multipliers), written as soon as
    it is computed (docs/database.md).

    sigma = ln |mu_1| / span [1/s] (span = m T, the time one period map spans), sigma_bar =
    sigma mu l^4 / EI; mu<k>_abs, mu<k>_arg: modulus and argument [rad] of the k-th multiplier
    by decreasing modulus (NULL when fewer were computed); multipliers: all of them as
    [[re, im], ...]; products: Jacobian-vector products of the Arnoldi step; evaluations:
    period maps of shooting + Arnoldi; orbit_residual: max |P(z) - z| of the orbit (scaled
    units); mode: .npy bytes of the complex (N, 3) position part of the leading mode
    (dimensionless, x / l; clamped nodes 0, 1 zero; scaled to max |node| = 1, phase such that
    that node's largest component is real). computed_in_run_id: the attempt that computed the
    row (another id than run_id when a resumed attempt took it over from an interrupted one)."""

    __tablename__ = "stability_results"
    __table_args__ = (Index("uq_stability_results_run_omega", "run_id", "omega", unique=True),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"),
                                        nullable=False)
    omega: Mapped[float] = mapped_column(Float, nullable=False)
    omega_bar: Mapped[float] = mapped_column(Float, nullable=False)
    sigma: Mapped[float] = mapped_column(Float, nullable=False)
    sigma_bar: Mapped[float] = mapped_column(Float, nullable=False)
    mu1_abs: Mapped[float | None] = mapped_column(Float)
    mu1_arg: Mapped[float | None] = mapped_column(Float)
    mu2_abs: Mapped[float | None] = mapped_column(Float)
    mu2_arg: Mapped[float | None] = mapped_column(Float)
    mu3_abs: Mapped[float | None] = mapped_column(Float)
    mu3_arg: Mapped[float | None] = mapped_column(Float)
    multipliers: Mapped[list | None] = mapped_column(JSON)
    span: Mapped[float | None] = mapped_column(Float)
    products: Mapped[int | None] = mapped_column(Integer)
    evaluations: Mapped[int | None] = mapped_column(Integer)
    transient_periods: Mapped[int | None] = mapped_column(Integer)
    orbit_residual: Mapped[float | None] = mapped_column(Float)
    orbit_converged: Mapped[bool | None] = mapped_column(Boolean)
    n_nodes: Mapped[int | None] = mapped_column(Integer)
    wall_seconds: Mapped[float | None] = mapped_column(Float)
    mode: Mapped[bytes | None] = mapped_column(LargeBinary)
    computed_in_run_id: Mapped[int | None] = mapped_column(Integer)
    created_at: Mapped[_dt.datetime] = mapped_column(DateTime, default=utcnow)


class GroupResult(Base):
    """Per-group derived quantities of one experiment: omega_b (Eq. S6 fit), C_tau and F_M of
    the runs with the same geometry and D_bar (helix_cli.analysis.shifts.summarize_groups).
    Derived from the stored runs and replaced as a whole for the experiment whenever they
    are recomputed (helix_cli.analysis.groups.refresh_groups, after every `helix run`)."""

    __tablename__ = "group_results"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    experiment_id: Mapped[int] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE"), nullable=False, index=True)
    pitch_ratio: Mapped[float | None] = mapped_column(Float)
    radius_ratio: Mapped[float | None] = mapped_column(Float)
    wall_distance_ratio: Mapped[float | None] = mapped_column(Float)   # NULL = no wall
    n_runs: Mapped[int] = mapped_column(Integer, nullable=False)
    run_ids: Mapped[list | None] = mapped_column(JSON)
    omega_b: Mapped[float | None] = mapped_column(Float)               # rad/s
    omega_b_ci95: Mapped[float | None] = mapped_column(Float)
    omega_b_sigma: Mapped[float | None] = mapped_column(Float)
    omega_b_method: Mapped[str | None] = mapped_column(String(32))
    omega_bar_b: Mapped[float | None] = mapped_column(Float)
    omega_bar_b_ci95: Mapped[float | None] = mapped_column(Float)
    C_tau: Mapped[float | None] = mapped_column(Float)                 # rad
    C_tau_ci95: Mapped[float | None] = mapped_column(Float)
    n_fit: Mapped[int] = mapped_column(Integer, nullable=False, default=0)
    F_M: Mapped[float | None] = mapped_column(Float)                   # N
    F_M_sigma: Mapped[float | None] = mapped_column(Float)
    F_M_bar: Mapped[float | None] = mapped_column(Float)
    F_M_omega: Mapped[float | None] = mapped_column(Float)             # rad/s
    F_M_omega_bar: Mapped[float | None] = mapped_column(Float)
    F_M_method: Mapped[str | None] = mapped_column(String(32))
    F_M_extrapolated: Mapped[float | None] = mapped_column(Float)
    inversion_error_mean: Mapped[float | None] = mapped_column(Float)
    flags: Mapped[list | None] = mapped_column(JSON)
    computed_at: Mapped[_dt.datetime] = mapped_column(DateTime, default=utcnow)


class Meta(Base):
    """Key/value facts about the database itself: schema_version (the number of the Alembic
    revision, kept for plain-SQL readers and for helix versions before Alembic)."""

    __tablename__ = "helix_meta"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    value: Mapped[str] = mapped_column(Text, nullable=False)

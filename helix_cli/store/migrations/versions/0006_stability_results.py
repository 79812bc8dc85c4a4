"""Schema version 6: the stability protocol (issue 12).

New table stability_results: one row per evaluated omega of a `protocol.kind: stability` run
(growth rate, leading Floquet multipliers, orbit residual, work, the leading mode as .npy
bytes; unique (run_id, omega)). run_results gains omega_b_stability [rad/s],
omega_b_stability_err [rad/s] (half the final Brent bracket), omega_bar_b_stability and
omega_bar_b_stability_err: NULL for simulation runs and for every row written before.

Revision ID: 0006
Revises: 0005
"""

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None

_RESULT_COLUMNS = ("omega_b_stability", "omega_b_stability_err", "omega_bar_b_stability",
                   "omega_bar_b_stability_err")


def upgrade() -> None:
    op.create_table(
        "stability_results",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("run_id", sa.Integer, sa.ForeignKey("runs.id", ondelete="CASCADE"),
                  nullable=False),
        sa.Column("omega", sa.Float, nullable=False),
        sa.Column("omega_bar", sa.Float, nullable=False),
        sa.Column("sigma", sa.Float, nullable=False),
        sa.Column("sigma_bar", sa.Float, nullable=False),
        sa.Column("mu1_abs", sa.Float),
        sa.Column("mu1_arg", sa.Float),
        sa.Column("mu2_abs", sa.Float),
        sa.Column("mu2_arg", sa.Float),
        sa.Column("mu3_abs", sa.Float),
        sa.Column("mu3_arg", sa.Float),
        sa.Column("multipliers", sa.JSON),
        sa.Column("span", sa.Float),
        sa.Column("products", sa.Integer),
        sa.Column("evaluations", sa.Integer),
        sa.Column("transient_periods", sa.Integer),
        sa.Column("orbit_residual", sa.Float),
        sa.Column("orbit_converged", sa.Boolean),
        sa.Column("n_nodes", sa.Integer),
        sa.Column("wall_seconds", sa.Float),
        sa.Column("mode", sa.LargeBinary),
        sa.Column("computed_in_run_id", sa.Integer),
        sa.Column("created_at", sa.DateTime, nullable=False),
    )
    op.create_index("uq_stability_results_run_omega", "stability_results", ["run_id", "omega"],
                    unique=True)
    for c in _RESULT_COLUMNS:
        op.add_column("run_results", sa.Column(c, sa.Float))
    op.execute("UPDATE helix_meta SET value = '6' WHERE \"key\" = 'schema_version'")


def downgrade() -> None:
    with op.batch_alter_table("run_results") as batch:
        for c in reversed(_RESULT_COLUMNS):
            batch.drop_column(c)
    op.drop_index("uq_stability_results_run_omega", table_name="stability_results")
    op.drop_table("stability_results")
    op.execute("UPDATE helix_meta SET value = '5' WHERE \"key\" = 'schema_version'")

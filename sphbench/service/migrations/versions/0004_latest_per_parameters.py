"""the project index's latest run per parameter set: parameters_digest joins ix_run_latest

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-25

A case run at several parameter sets on one commit (``sphbench gate`` runs a convergence
study's coarse resolutions beside the case's own) showed the newest of them on the index as
the case's verdict: a coarse run failing the gate meant for the finest. The index now takes
the newest run of each parameter set, and its covering index holds the digest in group order.
"""

from alembic import op


revision = '0004'
down_revision = '0003'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.drop_index('ix_run_latest', table_name='run')
    op.create_index('ix_run_latest', 'run',
                    ['project_id', 'branch_id', 'case', 'machine_id', 'parameters_digest', 'solver_id', 'id'])


def downgrade() -> None:
    op.drop_index('ix_run_latest', table_name='run')
    op.create_index('ix_run_latest', 'run', ['project_id', 'branch_id', 'case', 'machine_id', 'solver_id', 'id'])

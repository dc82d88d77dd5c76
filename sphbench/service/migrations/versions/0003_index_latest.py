"""an index covering the project index's query; results.nc blobs compressed with LZ4 on PostgreSQL

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-25

The index page groups a project's runs by branch, case, machine and solver and takes the
newest of each; with every grouped column and the id in one index the database reads only
the index, in group order (SQLite: 367 -> 21 ms at 10^5 runs).

A compare of two branches reads the runs at a few commits: ``ix_run_commit_id``.

PostgreSQL compresses a large value with pglz by default: storing an 80 kB results.nc took
2.9 ms, a third of an upload's time there; LZ4 (PostgreSQL 14 and later, where it was built
with it) took 0.6 ms. A server without it keeps pglz.
"""

import sqlalchemy as sa
from alembic import op


revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_index('ix_run_latest', 'run', ['project_id', 'branch_id', 'case', 'machine_id', 'solver_id', 'id'])
    op.create_index('ix_run_commit_id', 'run', ['commit_id'])
    bind = op.get_bind()
    if bind.dialect.name == "postgresql" and bind.dialect.server_version_info >= (14,):
        try:
            with bind.begin_nested():  # a failed ALTER would abort the whole migration's transaction
                op.execute("ALTER TABLE blob ALTER COLUMN data SET COMPRESSION lz4")
        except sa.exc.DBAPIError:  # built without LZ4
            pass


def downgrade() -> None:
    op.drop_index('ix_run_commit_id', table_name='run')
    op.drop_index('ix_run_latest', table_name='run')
    bind = op.get_bind()
    if bind.dialect.name == "postgresql" and bind.dialect.server_version_info >= (14,):
        op.execute("ALTER TABLE blob ALTER COLUMN data SET COMPRESSION default")

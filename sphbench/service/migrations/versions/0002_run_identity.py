"""a run is unique per project by its file's SHA-256, not by its run key

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-25

The run key names a computation's inputs: a rerun of unchanged inputs on a later commit or
another machine is a new sample of its series, which 0001 refused as "already stored". Data
at 0001 holds no two runs of a project with one file (the run key is inside the file, and
run keys were unique), so the new constraint holds on every existing row.
"""

from alembic import op
import sqlalchemy as sa


revision = '0002'
down_revision = '0001'
branch_labels = None
depends_on = None

# 0001 left its unique constraints unnamed: SQLite reflects them without a name, so a batch
# copy names them by this convention in order to drop one
CONVENTION = {"uq": "uq_%(table_name)s_%(column_0_name)s_%(column_1_name)s"}


def _old_name(bind) -> str:
    found = [u["name"] for u in sa.inspect(bind).get_unique_constraints("run")
             if u["column_names"] == ["project_id", "run_key"]]
    return found[0] or "uq_run_project_id_run_key"


def upgrade() -> None:
    old = _old_name(op.get_bind())
    with op.batch_alter_table('run', naming_convention=CONVENTION) as batch_op:
        batch_op.drop_constraint(old, type_='unique')
        batch_op.create_unique_constraint('uq_run_project_blob', ['project_id', 'blob_sha256'])
        batch_op.create_index('ix_run_run_key', ['project_id', 'run_key'], unique=False)


def downgrade() -> None:
    with op.batch_alter_table('run') as batch_op:
        batch_op.drop_index('ix_run_run_key')
        batch_op.drop_constraint('uq_run_project_blob', type_='unique')
        batch_op.create_unique_constraint('uq_run_project_id_run_key', ['project_id', 'run_key'])

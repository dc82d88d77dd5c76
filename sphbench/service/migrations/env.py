"""Alembic's environment for the service's schema. ``schema.upgrade`` configures Alembic in
code and hands over an open connection in ``config.attributes["connection"]``: no
alembic.ini is read, so migrations run the same from a checkout and from the wheel."""

from alembic import context

from sphbench.service.model import Base

connection = context.config.attributes["connection"]
context.configure(connection=connection, target_metadata=Base.metadata,
                  render_as_batch=connection.dialect.name == "sqlite")  # SQLite alters tables by copying them
with context.begin_transaction():
    context.run_migrations()

"""The database: an engine for a URL, and the schema brought to Alembic's newest revision
(``upgrade``), which ``sphbench server`` does at every start.

SQLite (the default, one file under ``--data``) takes one writer at a time: a write
transaction there begins with ``BEGIN IMMEDIATE``, so two concurrent uploads queue on the
lock (``busy_timeout``) instead of both reading and then failing to upgrade to a write.
"""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import Engine, create_engine, event

MIGRATIONS = Path(__file__).resolve().parent / "migrations"
WRITE = "sphbench_write"  # execution option marking a connection that will write


def engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        eng = create_engine(url, connect_args={"timeout": 60, "check_same_thread": False})

        @event.listens_for(eng, "connect")
        def _sqlite_pragmas(dbapi_conn, record):
            dbapi_conn.isolation_level = None  # SQLAlchemy's begin event below emits BEGIN itself
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")  # readers do not wait for the writer
            cur.execute("PRAGMA synchronous=NORMAL")  # with WAL: atomic, and a killed process loses no commit
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=60000")
            cur.close()

        @event.listens_for(eng, "begin")
        def _sqlite_begin(conn):
            conn.exec_driver_sql("BEGIN IMMEDIATE" if conn.get_execution_options().get(WRITE) else "BEGIN")

        return eng
    return create_engine(url, pool_pre_ping=True)


def alembic_config(connection):
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.attributes["connection"] = connection
    return cfg


def upgrade(eng: Engine, revision: str = "head") -> None:
    """Bring the database to the newest revision (creates the schema in an empty one)."""
    from alembic import command

    with eng.connect() as conn:
        sqlite = eng.dialect.name == "sqlite"
        if sqlite:  # a batch migration copies a table and drops the old one, which rows of others
            # reference: SQLite checks that unless told not to, and only outside a transaction
            conn.connection.dbapi_connection.execute("PRAGMA foreign_keys=OFF")
        command.upgrade(alembic_config(conn), revision)
        conn.commit()
        if sqlite:
            dbapi = conn.connection.dbapi_connection
            dangling = dbapi.execute("PRAGMA foreign_key_check").fetchall()
            dbapi.execute("PRAGMA foreign_keys=ON")
            if dangling:
                raise RuntimeError(f"the migration left rows whose references are gone: {dangling[:3]}")


def current(eng: Engine) -> str | None:
    from alembic.runtime.migration import MigrationContext

    with eng.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()

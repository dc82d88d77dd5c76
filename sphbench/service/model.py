"""The service's tables, as SQLAlchemy 2 typed ORM classes. The schema itself is created
and changed by the Alembic revisions in ``migrations/versions`` (``schema.upgrade``); these
classes must describe the schema that the newest revision leaves.

A run is one uploaded ``results.nc``, unique per project by the SHA-256 of the file's bytes:
the same file uploaded twice stores once. Its run key (the digest of what decides its numbers,
``sphbench.store.run_key``) names the computation, not one execution of it: a rerun of the same
inputs on a later commit or another machine is another file, so another run, one more sample of
its series. The file is kept whole, content-addressed in ``blob``, so a report can be rebuilt
from the server alone.
"""

from __future__ import annotations

from datetime import datetime, timezone

from sqlalchemy import (Boolean, DateTime, Float, ForeignKey, Index, Integer, LargeBinary, String, Text, UniqueConstraint)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def now() -> datetime:
    return datetime.now(timezone.utc)


class Base(DeclarativeBase):
    pass


class Project(Base):
    __tablename__ = "project"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    private: Mapped[bool] = mapped_column(Boolean, default=False)


class Token(Base):
    """A write token of one project: only the SHA-256 of the secret is kept."""

    __tablename__ = "token"
    id: Mapped[int] = mapped_column(primary_key=True)
    project_id: Mapped[int] = mapped_column(ForeignKey("project.id"), index=True)
    sha256: Mapped[str] = mapped_column(String(64), unique=True)
    created: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=now)
    revoked: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    project: Mapped[Project] = relationship()


class Solver(Base):
    """A solver at one code identity (``results.nc``'s ``solver_version``: the reference
    solver's includes a digest of its source); ``version`` is the identity's release part."""

    __tablename__ = "solver"
    __table_args__ = (UniqueConstraint("name", "identity"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    version: Mapped[str] = mapped_column(String(200))
    identity: Mapped[str] = mapped_column(String(200))


class Machine(Base):
    __tablename__ = "machine"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)   # results.nc's machine_id
    description: Mapped[str] = mapped_column(String(500), default="")


class Branch(Base):
    __tablename__ = "branch"
    __table_args__ = (UniqueConstraint("project_id", "name"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    project_id: Mapped[int] = mapped_column(ForeignKey("project.id"))
    name: Mapped[str] = mapped_column(String(200))


class Commit(Base):
    __tablename__ = "git_commit"  # COMMIT is an SQL keyword
    __table_args__ = (UniqueConstraint("project_id", "hash"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    project_id: Mapped[int] = mapped_column(ForeignKey("project.id"))
    hash: Mapped[str] = mapped_column(String(64))
    date: Mapped[str] = mapped_column(String(40), default="")     # ISO 8601 as git prints it


class Blob(Base):
    """A results.nc, by the SHA-256 of its bytes (kept in the database: one transaction
    stores a run and its file, or neither)."""

    __tablename__ = "blob"
    sha256: Mapped[str] = mapped_column(String(64), primary_key=True)
    size: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)


class Run(Base):
    __tablename__ = "run"
    # a series (thresholds): the runs of one project, branch, case, machine and parameters
    __table_args__ = (UniqueConstraint("project_id", "blob_sha256", name="uq_run_project_blob"),
                      Index("ix_run_series", "project_id", "branch_id", "case", "machine_id", "parameters_digest"),
                      Index("ix_run_run_key", "project_id", "run_key"),
                      # the index page's latest run per branch, case, machine, parameter set and solver, from
                      # the index alone
                      Index("ix_run_latest", "project_id", "branch_id", "case", "machine_id", "parameters_digest",
                            "solver_id", "id"))
    id: Mapped[int] = mapped_column(primary_key=True)
    project_id: Mapped[int] = mapped_column(ForeignKey("project.id"), index=True)
    case: Mapped[str] = mapped_column(String(100), index=True)
    solver_id: Mapped[int] = mapped_column(ForeignKey("solver.id"))
    machine_id: Mapped[int] = mapped_column(ForeignKey("machine.id"))
    branch_id: Mapped[int] = mapped_column(ForeignKey("branch.id"))
    commit_id: Mapped[int] = mapped_column(ForeignKey("git_commit.id"), index=True)  # compare's sides
    blob_sha256: Mapped[str] = mapped_column(ForeignKey("blob.sha256"))
    run_key: Mapped[str] = mapped_column(String(64))
    parameters_digest: Mapped[str] = mapped_column(String(64))
    overrides: Mapped[str] = mapped_column(Text, default="")       # the --set overrides, as TOML
    label: Mapped[str] = mapped_column(String(500), default="")
    status: Mapped[str] = mapped_column(String(200))
    run_created: Mapped[str] = mapped_column(String(40), default="")  # when it ran (results.nc's created)
    created: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=now, index=True)  # when it was stored
    # cost, as results.nc records it
    wall_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    compile_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    stepping_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    harness_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    steps: Mapped[int | None] = mapped_column(Integer, nullable=True)
    particle_steps_per_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    threads: Mapped[int | None] = mapped_column(Integer, nullable=True)

    solver: Mapped[Solver] = relationship()
    machine: Mapped[Machine] = relationship()
    branch: Mapped[Branch] = relationship()
    commit: Mapped[Commit] = relationship()
    metrics: Mapped[list[Metric]] = relationship(back_populates="run", cascade="all, delete-orphan")
    verdicts: Mapped[list[Verdict]] = relationship(back_populates="run", cascade="all, delete-orphan")


class Metric(Base):
    __tablename__ = "metric"
    __table_args__ = (UniqueConstraint("run_id", "name"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("run.id"), index=True)
    name: Mapped[str] = mapped_column(String(100))
    value: Mapped[float] = mapped_column(Float)
    run: Mapped[Run] = relationship(back_populates="metrics")


class Verdict(Base):
    """One gate judged on a run: ``bound`` as written (``<= 0.037``), ``source`` where the
    bound comes from (the case file's basis and references)."""

    __tablename__ = "verdict"
    __table_args__ = (UniqueConstraint("run_id", "metric"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("run.id"), index=True)
    metric: Mapped[str] = mapped_column(String(100))
    value: Mapped[float | None] = mapped_column(Float, nullable=True)
    passed: Mapped[bool] = mapped_column(Boolean)
    bound: Mapped[str] = mapped_column(String(200))
    source: Mapped[str] = mapped_column(String(500), default="")
    reported: Mapped[bool] = mapped_column(Boolean, default=False)
    overridden: Mapped[bool] = mapped_column(Boolean, default=False)
    run: Mapped[Run] = relationship(back_populates="verdicts")


class Alert(Base):
    """A sample that left its series' recent history (``thresholds``), or a gate that
    turned from pass to fail."""

    __tablename__ = "alert"
    id: Mapped[int] = mapped_column(primary_key=True)
    project_id: Mapped[int] = mapped_column(ForeignKey("project.id"), index=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("run.id"), index=True)
    kind: Mapped[str] = mapped_column(String(20))          # accuracy, speed, gate
    measure: Mapped[str] = mapped_column(String(100))
    value: Mapped[float | None] = mapped_column(Float, nullable=True)
    mean: Mapped[float | None] = mapped_column(Float, nullable=True)
    std: Mapped[float | None] = mapped_column(Float, nullable=True)
    samples: Mapped[int] = mapped_column(Integer, default=0)
    limit: Mapped[float | None] = mapped_column(Float, nullable=True)
    message: Mapped[str] = mapped_column(String(500))
    created: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=now, index=True)
    run: Mapped[Run] = relationship()

"""Write tokens, one project each: the secret is shown once when created, and only its
SHA-256 is stored; a presented token is hashed and compared in constant time."""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass

from sqlalchemy import bindparam, select
from sqlalchemy.orm import Session

from .model import Project, Token, now

PREFIX = "sbt_"
PROJECT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


class TokenError(ValueError):
    """A token command that cannot be carried out; the message is one line."""


def digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def project(session: Session, name: str, create: bool = False) -> Project | None:
    found = session.scalar(select(Project).where(Project.name == name))
    if found is None and create:
        if not PROJECT_NAME.fullmatch(name):
            raise TokenError(f"project {name!r}: letters, digits, '.', '_' and '-' only, 100 at most")
        found = Project(name=name, private=False)
        session.add(found)
        session.flush()
    return found


def create(session: Session, project_name: str, private: bool | None = None) -> str:
    """A new token for ``project_name`` (the project is created when new); the secret, which
    is not stored and cannot be shown again."""
    p = project(session, project_name, create=True)
    if private is not None:
        p.private = private
    secret = PREFIX + secrets.token_urlsafe(32)
    session.add(Token(project_id=p.id, sha256=digest(secret)))
    return secret


def revoke(session: Session, token_id: int) -> Token:
    t = session.get(Token, token_id)
    if t is None:
        raise TokenError(f"no token with id {token_id} (sphbench server token list)")
    if t.revoked is None:
        t.revoked = now()
    return t


@dataclass
class Listed:
    id: int
    project: str
    created: str
    revoked: str
    hash_prefix: str


def listing(session: Session) -> list[Listed]:
    rows = session.execute(select(Token, Project.name).join(Project).order_by(Token.id)).all()
    return [Listed(t.id, name, t.created.isoformat(timespec="seconds"),
                   t.revoked.isoformat(timespec="seconds") if t.revoked else "", t.sha256[:12]) for t, name in rows]


WRITER = (select(Project.id, Token.sha256, Project.name).join(Project)
          .where(Token.sha256 == bindparam("sha"), Token.revoked.is_(None)))


def writable(conn, project_name: str, secret: str | None) -> int | None:
    """The id of ``project_name`` when ``secret`` is a live token of it, in one statement built
    once (it runs before every upload). The lookup is by the hash of the secret (never by the
    secret), and the stored hash is compared once more in constant time, so no comparison's
    duration depends on how much of a guess was right."""
    if not secret:
        return None
    presented = digest(secret)
    row = conn.execute(WRITER, {"sha": presented}).first()
    if row is None:
        return None
    project_id, stored, owner = row
    ok = hmac.compare_digest(stored.encode(), presented.encode()) & hmac.compare_digest(owner.encode(),
                                                                                         project_name.encode())
    return project_id if ok else None


def check(session: Session, project_name: str, secret: str | None) -> bool:
    """Whether ``secret`` is a live token of ``project_name`` (``writable``)."""
    return writable(session.connection(), project_name, secret) is not None

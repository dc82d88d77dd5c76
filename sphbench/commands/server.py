"""``sphbench server``: the results service (``sphbench.service``), and its write tokens."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from ..case import CaseError
from ..exit_codes import EXIT_OK

DEFAULT_DATA = Path("sphbench-data")


def _database_options(p, top: bool = False) -> None:
    """--data and --db, on ``server`` and again on each token command (where a default
    would overwrite a value given before the command: only ``server``'s has one)."""
    p.add_argument("--data", type=Path, default=DEFAULT_DATA if top else argparse.SUPPRESS,
                   help=f"folder of the default SQLite database (default: {DEFAULT_DATA}/)")
    p.add_argument("--db", metavar="URL", default=None if top else argparse.SUPPRESS, help="database URL (default: sqlite:///DATA/sphbench.db; "
                                               "postgresql+psycopg://user@host/db for a team)")


def add_parser(sub):
    sv = sub.add_parser("server", help="the results service: uploads, a dashboard, alerts (needs the server extra)",
                        description="Serve the results service over HTTP (Starlette on uvicorn): solver CIs "
                                    "upload runs with `sphbench upload`, the dashboard shows the latest verdicts "
                                    "and the alerts. The database schema is brought to the newest revision at "
                                    "start. Binds 127.0.0.1 unless --host says otherwise. `sphbench server token "
                                    "create PROJECT` makes a write token. Needs pip install 'sphbench[server]'.")
    _database_options(sv, top=True)
    sv.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    sv.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    sv.add_argument("--thresholds", type=Path, metavar="TOML", help="alert thresholds per measure and project")
    actions = sv.add_subparsers(dest="server_action")
    token = actions.add_parser("token", help="write tokens: create, revoke, list")
    what = token.add_subparsers(dest="token_action", required=True)
    create = what.add_parser("create", help="a new write token for PROJECT (printed once; the project is created "
                                            "when new)")
    create.add_argument("project")
    create.add_argument("--private", action="store_true", default=None,
                        help="make the project's pages and API readable only with one of its tokens")
    _database_options(create)
    revoke = what.add_parser("revoke", help="revoke the token with this id (see token list)")
    revoke.add_argument("id", type=int)
    _database_options(revoke)
    _database_options(what.add_parser("list", help="every token: id, project, created, revoked, hash prefix"))
    return sv


def _url(args) -> str:
    if args.db:
        return args.db
    args.data.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{(args.data / 'sphbench.db').resolve()}"


def _need_extra() -> None:
    import importlib.util

    missing = [m for m in ("starlette", "uvicorn", "sqlalchemy", "alembic") if importlib.util.find_spec(m) is None]
    if missing:
        raise CaseError(f"sphbench server needs the server extra (pip install 'sphbench[server]'): "
                        f"{', '.join(missing)} not installed")


def _engine(args):
    from sqlalchemy.exc import ArgumentError, OperationalError

    from ..service import schema

    url = _url(args)
    try:
        eng = schema.engine(url)
        schema.upgrade(eng)
    except ImportError as e:  # a database whose driver is not installed
        raise CaseError(f"--db: {e} (pip install 'sphbench[server]')") from None
    except ArgumentError as e:
        raise CaseError(f"--db {url!r}: {e}") from None
    except OperationalError as e:
        raise CaseError(f"cannot open the database: {str(e.orig or e).splitlines()[0]}") from None
    return eng


def _tokens(args, console: Console) -> int:
    from sqlalchemy.orm import Session

    from ..service import tokens

    eng = _engine(args)
    lines = []  # printed once the transaction is committed: a closed pipe cannot lose a token
    try:
        with Session(eng) as session, session.begin():
            if args.token_action == "create":
                lines = [tokens.create(session, args.project, args.private),
                         f"a write token for project {args.project!r}; it is not stored and is shown only this once"]
            elif args.token_action == "revoke":
                t = tokens.revoke(session, args.id)
                lines = [f"token {t.id} of project {t.project.name!r} revoked"]
            else:
                lines = [f"{t.id}  {t.project}  created {t.created}  "
                         f"{'revoked ' + t.revoked if t.revoked else 'live'}  sha256 {t.hash_prefix}…"
                         for t in tokens.listing(session)]
    except tokens.TokenError as e:
        raise CaseError(str(e)) from None
    for line in lines:
        console.print(line, markup=False, highlight=False)
    return EXIT_OK


def run(args, console: Console) -> int:
    _need_extra()
    if args.server_action == "token":
        return _tokens(args, console)
    from ..service.thresholds import ThresholdError, Thresholds

    try:
        thresholds = Thresholds.load(args.thresholds)
    except (ThresholdError, OSError) as e:
        raise CaseError(f"--thresholds: {e}") from None
    eng = _engine(args)
    import uvicorn

    from ..runner import Interrupted
    from ..service.app import create_app

    console.print(f"sphbench server on http://{args.host}:{args.port}/ (database {eng.url.render_as_string()}); "
                  "Ctrl-C stops it", markup=False, highlight=False)
    config = uvicorn.Config(create_app(eng, thresholds), host=args.host, port=args.port, log_level="warning")
    server = uvicorn.Server(config)
    try:
        server.run()
    except SystemExit:  # uvicorn's way of saying it could not start (a port in use), already logged
        pass
    except (KeyboardInterrupt, Interrupted):  # uvicorn stops on the signal, then raises it again for us
        pass
    if not server.started:
        raise CaseError(f"server: could not serve on {args.host}:{args.port}")
    console.print("stopped", markup=False)
    return EXIT_OK

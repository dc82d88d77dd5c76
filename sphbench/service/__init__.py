"""The results service: solver CIs upload their runs (``sphbench upload``) to a server
(``sphbench server``) that keeps them in a database, tests every new sample against the
recent history of its series, and shows the latest verdicts and the alerts.

``client`` is the uploader and needs only the standard library (it works from the plain
wheel); every other module here needs the ``server`` extra (Starlette, uvicorn, SQLAlchemy,
Alembic, psycopg) and is imported only by ``sphbench server``.
"""

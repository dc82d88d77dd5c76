"""A server killed mid-upload: the installed ``sphbench server`` receives the headers and half
the body of an upload, or is inside the upload's database write (its run, metrics and verdicts
inserted, not committed), is killed with SIGKILL (no handler runs, nothing is flushed), and is
started again on the same database. No row of that run exists, the run stored before the kill
is intact (SQLite's file passes its integrity check), and the same upload sent whole succeeds."""

import signal
import socket
import threading
import time
from urllib.parse import urlsplit

from sqlalchemy import text

from service_support import Program, db_url, file_variants, postgres, real_run  # noqa: F401  (fixtures)
from sphbench.service import client, schema


def _half_sent(url: str, token: str, data: bytes) -> socket.socket:
    """An upload whose body stops halfway: the headers promise every byte, half arrive."""
    parts = urlsplit(url)
    sock = socket.create_connection((parts.hostname, parts.port), timeout=10)
    head = (f"POST /api/v1/projects/p/runs HTTP/1.1\r\nHost: {parts.netloc}\r\nAuthorization: Bearer {token}\r\n"
            f"Content-Type: application/x-netcdf\r\nContent-Length: {len(data)}\r\nX-Sphbench-Branch: main\r\n"
            f"X-Sphbench-Commit: abcdef12\r\n\r\n").encode()
    sock.sendall(head + data[:len(data) // 2])
    return sock


def _rows(db_url: str, run_key: str) -> dict[str, int]:
    eng = schema.engine(db_url)
    with eng.connect() as conn:
        one = lambda sql: conn.execute(text(sql), {"k": run_key}).scalar_one()  # noqa: E731
        out = {"runs": one("SELECT count(*) FROM run WHERE run_key = :k"),
               "metrics": one("SELECT count(*) FROM metric JOIN run ON run.id = metric.run_id WHERE run_key = :k"),
               "all runs": conn.execute(text("SELECT count(*) FROM run")).scalar_one()}
        if eng.dialect.name == "sqlite":
            assert conn.execute(text("PRAGMA integrity_check")).scalar_one() == "ok"
    eng.dispose()
    return out


def test_a_server_killed_mid_upload_keeps_nothing_of_it_and_takes_it_whole_after_a_restart(db_url, real_run):
    (before_key, before), (key, data) = file_variants(real_run, 2)
    server = Program(db_url)
    sock = None
    try:
        token = server.token("p")
        assert client.post(server.url, "p", token, before, "main", "abcdef12").kind == "stored"
        sock = _half_sent(server.url, token, data)
        time.sleep(0.5)  # the server holds the connection and waits for the rest of the body
        assert server.proc.poll() is None
        server.kill()
        assert server.proc.returncode == -signal.SIGKILL
    finally:
        if sock is not None:
            sock.close()
        server.stop()
    assert _rows(db_url, key) == {"runs": 0, "metrics": 0, "all runs": 1}
    again = Program(db_url)
    try:
        reply = client.post(again.url, "p", token, data, "main", "abcdef12")
        assert reply.kind == "stored", reply
        assert client.post(again.url, "p", token, before, "main", "abcdef12").kind == "already stored"
    finally:
        again.stop()
    rows = _rows(db_url, key)
    assert rows["runs"] == 1 and rows["metrics"] > 0 and rows["all runs"] == 2


def test_a_server_killed_inside_the_database_write_leaves_no_row_of_the_run(db_url, real_run, tmp_path):
    ((key, data),) = file_variants(real_run, 1)
    marker = tmp_path / "inside-the-write"
    server = Program(db_url, env={"SPHBENCH_TEST_PAUSE_FILE": str(marker)})
    replies = []
    sender = None
    try:
        token = server.token("p")
        sender = threading.Thread(target=lambda: replies.append(
            client.post(server.url, "p", token, data, "main", "abcdef12", tries=1, timeout=120)))
        sender.start()
        deadline = time.monotonic() + 60
        while not marker.exists():  # the run is inserted; its transaction is open
            assert time.monotonic() < deadline and server.proc.poll() is None, "the upload never reached the write"
            time.sleep(0.05)
        server.kill()
        assert server.proc.returncode == -signal.SIGKILL
    finally:
        server.stop()
        if sender is not None:
            sender.join(60)
    assert [r.kind for r in replies] == ["unreachable"]
    assert _rows(db_url, key) == {"runs": 0, "metrics": 0, "all runs": 0}
    again = Program(db_url)
    try:
        assert client.post(again.url, "p", token, data, "main", "abcdef12").kind == "stored"
    finally:
        again.stop()
    assert _rows(db_url, key)["runs"] == 1

"""``sphbench serve``: the published site on 127.0.0.1 (unless told otherwise), rebuilt as new
results land.

Given a results folder (one with ``runs/``), the site is published into ``<folder>/site``
and republished whenever a run folder appears or a ``results.nc`` is written, checked every
``interval`` seconds: a live view of a sweep in progress. Given a published site, it is
served as it is. The standard library's threading HTTP server serves files below the site
folder only (its handler resolves every path inside it).
"""

from __future__ import annotations

import functools
import signal
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from . import store


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:  # a request log line per figure would bury the console
        pass


def _signature(results: Path) -> tuple:
    """What changes when a run starts or ends."""
    return tuple((r.dir.name, r.complete) for r in store.runs(results))


def site_for(folder: Path) -> tuple[Path, Path | None]:
    """(site folder to serve, results folder to watch or None)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise OSError(f"{folder}: not a folder")
    if (folder / store.RUNS).is_dir():
        return folder / "site", folder
    if (folder / "index.html").is_file():
        return folder, None
    raise OSError(f"{folder}: neither a results folder (no runs/) nor a published site (no index.html)")


def serve(folder: Path, port: int = 8000, host: str = "127.0.0.1", interval: float = 2.0, console=None) -> None:
    """Serve until SIGINT (Ctrl-C) or SIGTERM, then shut down cleanly (run in the main thread)."""
    from .report import publish

    site, results = site_for(folder)
    if results is not None:
        publish([results], site)
    if not 0 <= port <= 65535:
        raise OSError(f"--port {port}: not a port number")
    try:
        server = ThreadingHTTPServer((host, port), functools.partial(_Quiet, directory=str(site)))
    except OSError as e:
        raise OSError(f"--port {port}: cannot listen on {host} ({e.strerror or e})") from None
    stop = threading.Event()

    def watch() -> None:
        seen = _signature(results)
        while not stop.wait(interval):
            now = _signature(results)
            if now != seen:
                publish([results], site)
                seen = now

    watcher = threading.Thread(target=watch, daemon=True) if results is not None else None
    if watcher:
        watcher.start()
    if console is not None:
        console.print(f"serving {site} on http://{host}:{server.server_address[1]}/"
                      f"{' (rebuilt as results land in ' + str(results) + ')' if results else ''}; Ctrl-C stops",
                      markup=False)
    def shut_down(signum, frame):  # from the main thread, which serve_forever holds: ask another thread
        threading.Thread(target=server.shutdown, daemon=True).start()

    # a handler, not KeyboardInterrupt: an exception can land where Python swallows it
    previous = {sig: signal.signal(sig, shut_down) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        server.serve_forever(poll_interval=0.2)
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        stop.set()
        server.server_close()
        if watcher:
            watcher.join(timeout=interval + 5)

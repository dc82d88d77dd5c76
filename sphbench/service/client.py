"""``sphbench upload``'s side of the service: each run of a results folder sent to the
server as its results.nc (the protocol is in ``app``). Standard library HTTP only, so
uploading works from the plain wheel without the ``server`` extra.

A connection that fails (refused, reset, timed out, or a 502/503/504 from a proxy) is
tried again after 0.5, 1, 2 s (``backoff`` doubles); any other answer is final.
"""

from __future__ import annotations

import json
import subprocess
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field

RETRIED_STATUSES = (502, 503, 504)
UNEXPECTED = "unexpected answer from the server"


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    """A redirect is refused, not followed: urllib would turn the POST into a GET, send the
    token along to whatever host the redirect names, and read the run list as "stored"."""

    def redirect_request(self, req, fp, code, msg, headers, newurl):
        raise urllib.error.HTTPError(req.full_url, code, f"redirected to {newurl[:200]}: not followed", headers, fp)


_OPENER = urllib.request.build_opener(_NoRedirect)


@dataclass
class Reply:
    kind: str                    # "stored", "already stored", "refused", "unreachable"
    detail: str = ""
    alerts: list[dict] = field(default_factory=list)
    http_status: int | None = None


def post(url: str, project: str, token: str, data: bytes, branch: str, commit: str, commit_date: str = "",
         tries: int = 4, backoff: float = 0.5, timeout: float = 60.0) -> Reply:
    endpoint = f"{url.rstrip('/')}/api/v1/projects/{urllib.request.quote(project, safe='')}/runs"
    headers = {"Authorization": f"Bearer {token}", "Content-Type": "application/x-netcdf",
               "X-Sphbench-Branch": branch, "X-Sphbench-Commit": commit, "X-Sphbench-Commit-Date": commit_date}
    last = ""
    for attempt in range(tries):
        if attempt:
            time.sleep(backoff * 2 ** (attempt - 1))
        request = urllib.request.Request(endpoint, data=data, headers=headers, method="POST")
        try:
            with _OPENER.open(request, timeout=timeout) as response:
                return _answer(response.read(), response.status)
        except urllib.error.HTTPError as e:
            if 300 <= e.code < 400:
                e.close()
                return Reply("refused", f"{UNEXPECTED} (HTTP {e.code}, {e.reason})", http_status=e.code)
            if e.code in RETRIED_STATUSES:
                last = f"HTTP {e.code}"
                continue
            return Reply("refused", _message(e), http_status=e.code)
        except (urllib.error.URLError, ConnectionError, TimeoutError) as e:
            last = str(getattr(e, "reason", e))
    return Reply("unreachable", f"{endpoint}: {last} (after {tries} tries)")


def _answer(raw: bytes, status: int) -> Reply:
    """The service's reply to an upload, or a refusal when the answer is not one: anything
    but a JSON object naming a known status (a proxy's page, some other server's JSON)."""
    try:
        body = json.loads(raw)
    except ValueError:  # JSONDecodeError, and bytes that are not UTF-8
        body = None
    if not isinstance(body, dict) or body.get("status") not in ("stored", "already stored"):
        return Reply("refused", UNEXPECTED, http_status=status)
    alerts = body.get("alerts", [])
    if not isinstance(alerts, list) or not all(isinstance(a, dict) and "message" in a for a in alerts):
        return Reply("refused", UNEXPECTED, http_status=status)
    return Reply(body["status"], "", alerts, status)


def _message(e: urllib.error.HTTPError) -> str:
    raw = e.read()
    try:
        message = str(json.loads(raw)["error"])
        return f"HTTP {e.code}: {message}" if e.code >= 500 else message
    except (ValueError, KeyError, TypeError):
        return f"HTTP {e.code}: {raw[:200].decode(errors='replace').strip() or e.reason}"


def _git(*args: str) -> str:
    try:
        done = subprocess.run(["git", *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""


def branch_here() -> str:
    """The branch checked out in the current folder, or "" (not a repository, detached)."""
    name = _git("rev-parse", "--abbrev-ref", "HEAD")
    return "" if name == "HEAD" else name


def commit_of(attrs: dict) -> tuple[str, str]:
    """(commit, date) a run was made at: its own ``git_commit`` when it ran from a checkout,
    else the commit checked out in the current folder, else ("unknown", "")."""
    own = str(attrs.get("git_commit", ""))
    if own not in ("", "none", "unknown"):
        return own, str(attrs.get("git_commit_date", ""))
    here = _git("show", "-s", "--format=%H %cI", "HEAD")
    if here:
        commit, _, date = here.partition(" ")
        return commit, date
    return "unknown", ""

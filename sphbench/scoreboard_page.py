"""The scoreboard's page: one self-contained HTML file (inline CSS and SVG, no script).

Per solver a row of verdicts and times to pass across the cases; per case a plot of each gated
metric against run time (wall less compile), one curve per solver with the gate's bound drawn,
and the time each solver takes to reach each bound. The machine, the thread counts and the solvers'
versions head the page.
"""

from __future__ import annotations

import datetime
import html
import math
from pathlib import Path

import xarray as xr

from . import __version__, case as case_mod, store
from .gates import bound_kind, metric_gates
from .report import CSS, SCOREBOARD_PAGE
from .report.figures import _axes, _svg
from .results import machine
from .scoreboard import run_time


def _esc(x) -> str:
    return html.escape(str(x))


def _threads(value) -> str:
    """A thread count as a results file records it (an int, or NaN where a solver reports none)."""
    try:
        n = int(value)
        return f"{n} thread{'s' if n != 1 else ''}"
    except (TypeError, ValueError):
        return "threads not recorded"


def versions(entries) -> dict[str, set]:
    """Solver label -> the versions and thread counts its runs recorded."""
    out: dict[str, set] = {}
    for e in entries:
        for r in e.runs:
            if r.path is None:
                continue
            with xr.open_dataset(r.path) as ds:
                out.setdefault(e.contender, set()).add(f"{ds.attrs.get('solver_version', '?')}, "
                                                       f"{_threads(ds.attrs.get('threads'))}")
    return out


def _plot(case: str, metric: str, spec: dict, entries) -> str:
    """The metric against run time (``scoreboard.run_time``), one curve per solver, and the
    bound: |value| on log axes for a one-sided bound; the signed value against log time between
    an interval's two bounds."""
    kind = bound_kind(spec)
    interval = kind == "within"
    fig, ax = _axes("run time, wall less compile (s)", metric if interval else f"|{metric}|",
                    f"{case}: {metric} against cost")
    drawn = False
    for e in entries:
        pts = [(run_time(r), r.metrics[metric] if interval else abs(r.metrics[metric])) for r in e.runs
               if r.status == "completed" and math.isfinite(r.metrics.get(metric, math.nan)) and run_time(r) > 0
               and (interval or r.metrics[metric] != 0)]
        if pts:
            x, y = zip(*sorted(pts))
            (ax.semilogx if interval else ax.loglog)(x, y, "-o", ms=3, label=e.contender)
            drawn = True
    bounds = list(spec[kind]) if interval else [spec[kind]] if spec[kind] > 0 else []
    for i, b in enumerate(bounds):
        ax.axhline(b, color="black", lw=1.0, ls="--", label=("bounds" if interval else "bound") if i == 0 else None)
    if drawn:
        ax.legend(fontsize=7)
    return _svg(fig)


def _case_section(case: str, entries) -> str:
    gates = metric_gates(case_mod.load(case)["gates"])
    parts = [f'<h2 id="{_esc(case)}">{_esc(case)}</h2>']
    rows = ["<tr><th>solver</th><th>particles across</th>"
            + "".join(f"<th>{_esc(m)}{' (reported)' if s.get('reported') else ''}</th>" for m, s in gates.items())
            + "<th>time to pass</th></tr>"]
    for e in entries:
        across = ", ".join(str(r.overrides.get("resolution.particles_across")) for r in e.runs)
        if e.refused:
            rows.append(f"<tr><td>{_esc(e.contender)}</td><td>{_esc(across)}</td>"
                        f'<td colspan="{len(gates) + 1}">refused: {_esc(e.refused)}</td></tr>')
            continue
        cells = "".join(f"<td>{_esc(e.reach[m].text())}</td>" for m in gates)
        rows.append(f"<tr><td>{_esc(e.contender)}</td><td>{_esc(across)}</td>{cells}"
                    f"<td><b>{_esc(e.time_to_pass.text())}</b></td></tr>")
    parts.append("<p>Wall time to reach each bound, interpolated on the error-cost curve.</p>")
    parts.append("<table>" + "".join(rows) + "</table>")
    ran = [e for e in entries if not e.refused]
    figs = [_plot(case, m, s, ran) for m, s in gates.items() if not s.get("reported")]
    parts.append('<div class="figs">' + "".join(figs) + "</div>")
    return "".join(parts)


def _matrix(entries, cases: list[str]) -> str:
    solvers = list(dict.fromkeys(e.contender for e in entries))
    by = {(e.contender, e.case): e for e in entries}
    head = "<tr><th>solver</th>" + "".join(f'<th><a href="#{_esc(c)}">{_esc(c)}</a></th>' for c in cases) + "</tr>"
    rows = []
    for s in solvers:
        cells = []
        for c in cases:
            e = by.get((s, c))
            if e is None:
                cells.append("<td>-</td>")
                continue
            kind, text = e.headline()
            css = {"pass": "pass", "fail": "fail", "refused": "meta", "no gate": "meta"}.get(kind, "unstable")
            cells.append(f'<td class="{css}">{_esc(text)}</td>')
        rows.append(f"<tr><td>{_esc(s)}</td>{''.join(cells)}</tr>")
    return "<table>" + head + "".join(rows) + "</table>"


def write_page(entries, out: Path) -> Path:
    """``out``/scoreboard.html for ``entries`` (``scoreboard.run_scoreboard``), written whole
    or not at all."""
    cases = list(dict.fromkeys(e.case for e in entries))
    solver_versions = versions(entries)
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    body = [f"<h1>sphbench scoreboard</h1><p class=\"meta\">sphbench {_esc(__version__)}, {_esc(stamp)}, "
            f"{_esc(machine())}</p>",
            "<p>The run time (wall time less compiling) each solver takes to pass every gated metric of each "
            "case, interpolated along its runs at three resolutions; 'not reached' when its finest run fails a "
            "gate.</p>",
            _matrix(entries, cases),
            "<ul>" + "".join(f"<li>{_esc(s)}: {_esc('; '.join(sorted(v)))}</li>" for s, v in solver_versions.items()) + "</ul>"]
    body += [_case_section(c, [e for e in entries if e.case == c]) for c in cases]
    page = (f"<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>sphbench scoreboard</title>"
            f"<style>{CSS}</style></head><body>{''.join(body)}</body></html>")
    Path(out).mkdir(parents=True, exist_ok=True)
    return store.write_text_atomic(page, Path(out) / SCOREBOARD_PAGE)

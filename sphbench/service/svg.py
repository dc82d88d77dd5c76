"""A line chart as inline SVG, written by hand (no plotting library in the server, nothing
fetched by the page): lines of points over dates, or of a metric against a run's time on log
axes (an error-cost curve), each point a link, and horizontal bound lines. Axis ticks are the
extremes and the middle, labelled in the data's own units."""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime
from html import escape

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#7f7f7f")
W, H, LEFT, RIGHT, TOP, BOTTOM = 720, 260, 70, 190, 24, 36


@dataclass
class Point:
    when: datetime
    value: float
    href: str
    title: str


def _ticks(lo: float, hi: float) -> list[float]:
    return [lo, (lo + hi) / 2, hi] if hi > lo else [lo]


def chart(title: str, lines: dict[str, list[Point]], bounds: list[tuple[str, float]], unit: str = "") -> str:
    """``lines``: name -> points (any order) over dates; ``bounds``: (label, value) drawn across."""
    def date(t: float) -> str:
        return datetime.fromtimestamp(t, tz=tz).strftime("%Y-%m-%d %H:%M")

    tz = next((p.when.tzinfo for line in lines.values() for p in line), None)
    xy = {name: [(p.when.timestamp(), p.value, p) for p in line] for name, line in lines.items()}
    return _draw(title, xy, bounds, date, lambda v: f"{v:.4g}", title + (f" [{unit}]" if unit else ""))


@dataclass
class CostPoint:
    """A point of an error-cost curve: a run's cost (s) and its value of a metric."""

    cost: float
    value: float
    href: str
    title: str


def cost_chart(title: str, lines: dict[str, list[CostPoint]], bounds: list[tuple[str, float]],
               log_value: bool = True) -> str:
    """A metric against a run's cost in seconds, both on log axes (``log_value``: |value|; else the signed value
    against log time, as for an interval's bounds); a point or bound that a log axis cannot place
    (zero, or not finite) is left out."""
    def fits(c: float, v: float) -> bool:
        return math.isfinite(c) and c > 0 and math.isfinite(v) and (v != 0 or not log_value)

    fy = (lambda v: math.log10(abs(v))) if log_value else (lambda v: v)  # noqa: E731
    xy = {name: [(math.log10(p.cost), fy(p.value), p) for p in line if fits(p.cost, p.value)]
          for name, line in lines.items()}
    bounds = [(label, fy(b)) for label, b in bounds if fits(1.0, b)]
    return _draw(title, xy, bounds, lambda t: f"{10 ** t:.3g} s",
                 (lambda v: f"{10 ** v:.3g}") if log_value else (lambda v: f"{v:.4g}"))


def _draw(title: str, lines: dict[str, list[tuple[float, float, Point | CostPoint]]], bounds: list[tuple[str, float]],
          x_text, y_text, heading: str = "") -> str:
    """The chart on numeric axes: ``lines`` name -> (x, y, point: its link and title); ``x_text``
    and ``y_text`` label a tick at an x or y (the axes may be transformed, e.g. logarithmic);
    ``heading`` is shown above it (the title, by default)."""
    pts = [(x, y) for line in lines.values() for x, y, _ in line]
    if not pts:
        return f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="40" role="img"><title>{escape(title)}' \
               f'</title><text x="4" y="24">{escape(title)}: no point</text></svg>'
    t0, t1 = min(x for x, _ in pts), max(x for x, _ in pts)
    values = [y for _, y in pts] + [b for _, b in bounds]
    lo, hi = min(values), max(values)
    pad = (hi - lo) * 0.08 or abs(hi) * 0.1 or 1.0
    lo, hi = lo - pad, hi + pad
    pw, ph = W - LEFT - RIGHT, H - TOP - BOTTOM
    x = lambda t: LEFT + (pw * (t - t0) / (t1 - t0) if t1 > t0 else pw / 2)  # noqa: E731
    y = lambda v: TOP + ph * (hi - v) / (hi - lo)  # noqa: E731
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img" '
           f'font-family="sans-serif" font-size="11"><title>{escape(title)}</title>',
           f'<text x="{LEFT}" y="14" font-weight="bold">{escape(heading or title)}</text>',
           f'<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="#999"/>']
    for v in _ticks(lo + pad, hi - pad):
        out.append(f'<text x="{LEFT - 4}" y="{y(v) + 4:.1f}" text-anchor="end">{escape(y_text(v))}</text>')
    for t in sorted({t0, t1}):
        out.append(f'<text x="{x(t):.1f}" y="{H - BOTTOM + 14}" text-anchor="middle">{escape(x_text(t))}</text>')
    for label, b in bounds:
        out.append(f'<line x1="{LEFT}" x2="{LEFT + pw}" y1="{y(b):.1f}" y2="{y(b):.1f}" stroke="#a00" '
                   f'stroke-dasharray="5,4" class="bound"/><text x="{LEFT + pw - 4}" y="{y(b) - 4:.1f}" '
                   f'text-anchor="end" fill="#a00">{escape(label)}</text>')
    for k, (name, line) in enumerate(sorted(lines.items())):
        colour = PALETTE[k % len(PALETTE)]
        line = sorted(line, key=lambda p: p[0])
        xy = " ".join(f"{x(px):.1f},{y(py):.1f}" for px, py, _ in line)
        out.append(f'<polyline points="{xy}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
        out.extend(f'<a href="{escape(p.href)}"><circle cx="{x(px):.1f}" cy="{y(py):.1f}" r="3.5" '
                   f'fill="{colour}"><title>{escape(p.title)}</title></circle></a>' for px, py, p in line)
        out.append(f'<rect x="{W - RIGHT + 10}" y="{TOP + 16 * k}" width="10" height="10" fill="{colour}"/>'
                   f'<text x="{W - RIGHT + 24}" y="{TOP + 16 * k + 9}">{escape(name[:30])}</text>')
    out.append("</svg>")
    return "".join(out)


def ratios(title: str, rows: list[tuple[str, float, str]]) -> str:
    """Horizontal bars of B / A per metric on a log scale (1 in the middle, from 1/10 to 10),
    coloured by verdict: ``rows`` is (metric, ratio, verdict); a ratio that is not a finite
    positive number gets no bar."""
    colour = {"worse": "#d62728", "better": "#2ca02c"}
    left, bar, width = 170, 16, 360
    height = TOP + bar * len(rows) + 20
    mid = left + width / 2
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{left + width + 80}" height="{height}" role="img" '
           f'font-family="sans-serif" font-size="11"><title>{escape(title)}</title>',
           f'<text x="4" y="14" font-weight="bold">{escape(title)}</text>']
    for k, (metric, ratio, verdict) in enumerate(rows):
        y0 = TOP + bar * k
        out.append(f'<text x="{left - 6}" y="{y0 + 11}" text-anchor="end">{escape(metric[:28])}</text>')
        if math.isfinite(ratio) and ratio > 0:
            end = mid + width / 2 * max(-1.0, min(1.0, math.log10(ratio)))
            out.append(f'<rect x="{min(mid, end):.1f}" y="{y0 + 2}" width="{abs(end - mid):.1f}" height="{bar - 4}" '
                       f'fill="{colour.get(verdict, "#999")}"><title>{escape(f"{metric}: B / A = {ratio:.4g}, {verdict}")}'
                       f'</title></rect><text x="{left + width + 6}" y="{y0 + 11}">{ratio:.3g}</text>')
    out.append(f'<line x1="{mid}" x2="{mid}" y1="{TOP - 4}" y2="{height - 14}" stroke="#333"/>'
               f'<text x="{mid}" y="{height - 2}" text-anchor="middle">B / A = 1 (log scale, 0.1 to 10)</text></svg>')
    return "".join(out)

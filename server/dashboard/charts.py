"""Server-rendered SVG charts: a time series chart and an attendance calendar.

Colours are Okabe–Ito (distinguishable with the common colour-vision deficiencies) and every
series also has its own marker shape. Each point carries `data-value` and `data-time` and a
`<title>`, so a screen reader, a tooltip and a test can all read the numbers behind the picture.
"""

from __future__ import annotations

import math
from datetime import UTC, date, datetime, timedelta

from markupsafe import Markup, escape

OKABE_ITO = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
MARKERS = ("circle", "square", "diamond", "triangle")
W, H = 720, 320
LEFT, RIGHT, TOP, BOTTOM = 70, 20, 20, 50


def _nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    if hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / count
    step = 10 ** math.floor(math.log10(raw))
    step *= next(m for m in (1, 2, 5, 10) if m * step >= raw)
    first = math.floor(lo / step) * step
    return [first + i * step for i in range(int(math.ceil((hi - first) / step)) + 1)]


def _marker(shape: str, x: float, y: float, colour: str) -> str:
    if shape == "square":
        return f'<rect x="{x - 5:.1f}" y="{y - 5:.1f}" width="10" height="10" fill="{colour}"/>'
    if shape == "diamond":
        return (
            f'<polygon points="{x:.1f},{y - 7:.1f} {x + 7:.1f},{y:.1f} {x:.1f},{y + 7:.1f} '
            f'{x - 7:.1f},{y:.1f}" fill="{colour}"/>'
        )
    if shape == "triangle":
        return (
            f'<polygon points="{x:.1f},{y - 7:.1f} {x + 6:.1f},{y + 5:.1f} {x - 6:.1f},{y + 5:.1f}" fill="{colour}"/>'
        )
    return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="5" fill="{colour}"/>'


def line_chart(series: dict[str, list[tuple[datetime, float]]], title: str, y_label: str, chart_id: str) -> Markup:
    """One line per series over a shared time axis, with a legend."""
    points = [p for pts in series.values() for p in pts]
    t0 = min(t for t, _ in points).timestamp()
    t1 = max(t for t, _ in points).timestamp()
    span = max(t1 - t0, 86400.0)
    ticks = _nice_ticks(min(v for _, v in points), max(v for _, v in points))
    y0, y1 = ticks[0], ticks[-1]

    def px(t: datetime) -> float:
        return LEFT + (t.timestamp() - t0) / span * (W - LEFT - RIGHT)

    def py(v: float) -> float:
        return TOP + (1 - (v - y0) / (y1 - y0)) * (H - TOP - BOTTOM)

    out = [
        f'<svg id="{escape(chart_id)}" class="chart" viewBox="0 0 {W} {H}" role="img" '
        f'aria-label="{escape(title)}" xmlns="http://www.w3.org/2000/svg">',
        f"<title>{escape(title)}</title>",
    ]
    for v in ticks:
        out.append(
            f'<line x1="{LEFT}" x2="{W - RIGHT}" y1="{py(v):.1f}" y2="{py(v):.1f}" class="grid"/>'
            f'<text x="{LEFT - 8}" y="{py(v) + 6:.1f}" text-anchor="end">{v:g}</text>'
        )
    day0 = datetime.fromtimestamp(t0, UTC).date()
    days = max(1, int(span // 86400))
    step = max(1, math.ceil(days / 5))
    for k in range(0, days + 1, step):
        d = day0 + timedelta(days=k)
        x = LEFT + (k * 86400) / span * (W - LEFT - RIGHT)
        out.append(f'<text x="{x:.1f}" y="{H - BOTTOM + 24}" text-anchor="middle">{d:%m-%d}</text>')
    out.append(
        f'<text x="16" y="{TOP + (H - TOP - BOTTOM) / 2:.0f}" class="axis-label" text-anchor="middle" '
        f'transform="rotate(-90 16 {TOP + (H - TOP - BOTTOM) / 2:.0f})">{escape(y_label)}</text>'
    )
    for i, (name, pts) in enumerate(series.items()):
        colour, shape = OKABE_ITO[i % len(OKABE_ITO)], MARKERS[i % len(MARKERS)]
        path = " ".join(f"{px(t):.1f},{py(v):.1f}" for t, v in pts)
        out.append(
            f'<g class="series" data-series="{escape(name)}">'
            f'<polyline points="{path}" fill="none" stroke="{colour}" stroke-width="3"/>'
        )
        for t, v in pts:
            out.append(
                f'<g class="point" data-time="{t.isoformat()}" data-value="{v:.4f}">'
                f"<title>{escape(name)} {t:%Y-%m-%d}: {v:.1f}</title>"
                f"{_marker(shape, px(t), py(v), colour)}</g>"
            )
        out.append("</g>")
    out.append("</svg>")
    legend = "".join(
        f'<li><svg width="24" height="24" aria-hidden="true">'
        f"{_marker(MARKERS[i % len(MARKERS)], 12, 12, OKABE_ITO[i % len(OKABE_ITO)])}</svg>"
        f"{escape(name)}</li>"
        for i, name in enumerate(series)
    )
    return Markup("".join(out) + f'<ul class="legend">{legend}</ul>')


def calendar(attended: set[date], today: date, weekdays: list[str], attended_label: str, weeks: int = 12) -> Markup:
    """A grid of the last `weeks` weeks (Monday first); attended days filled, with a tick."""
    cell, gap, left, top = 34, 6, 60, 30
    monday = today - timedelta(days=today.weekday()) - timedelta(weeks=weeks - 1)
    width = left + weeks * (cell + gap)
    out = [
        f'<svg class="calendar" viewBox="0 0 {width} {top + 7 * (cell + gap)}" role="img" '
        f'aria-label="{escape(attended_label)}" xmlns="http://www.w3.org/2000/svg">'
    ]
    for row, name in enumerate(weekdays):
        out.append(
            f'<text x="{left - 8}" y="{top + row * (cell + gap) + cell * 0.7:.0f}" '
            f'text-anchor="end">{escape(name)}</text>'
        )
    for week in range(weeks):
        first = monday + timedelta(weeks=week)
        if week % 2 == 0:
            out.append(f'<text x="{left + week * (cell + gap)}" y="20">{first:%m/%d}</text>')
        for row in range(7):
            day = first + timedelta(days=row)
            if day > today:
                continue
            x, y = left + week * (cell + gap), top + row * (cell + gap)
            went = day in attended
            out.append(
                f'<g class="day{" attended" if went else ""}" data-day="{day.isoformat()}">'
                f"<title>{day.isoformat()}{' ' + escape(attended_label) if went else ''}</title>"
                f'<rect x="{x}" y="{y}" width="{cell}" height="{cell}" rx="4"/>'
                + (f'<path d="M{x + 8} {y + 18} l7 7 l12 -14" class="tick"/>' if went else "")
                + "</g>"
            )
    out.append("</svg>")
    return Markup("".join(out))

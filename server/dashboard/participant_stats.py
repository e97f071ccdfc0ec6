"""What a caregiver reads off a participant's results: attendance per week and per day, the trend
of their movement match (0-100, higher is better; each session's best repetition), the range of
motion of each arm's θ2–θ4 per session, and chart series small enough to draw fast.

Input is the REST API's result list (`GET /api/participants/{id}/results`). A day counts as
attended when at least one exercise ended on it (UTC dates). Results stored before the movement
match existed have none and are left out of its chart and trend (their DTW stays in the CSV).
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from datetime import date, datetime, timedelta
from statistics import fmean
from typing import Any

from pydantic import TypeAdapter

from server.api.schemas import ResultOut
from server.protocol.records import ExerciseOutcome, record_fields

ARMS = ("left", "right")
ANGLES = ("theta2", "theta3", "theta4")
MAX_POINTS = 120  # per series; more are averaged per day, then per week, 2 weeks, …
TREND_SESSIONS = 3  # the latest sessions compared with the ones before them
TREND_CHANGE = 0.05  # a smaller relative change counts as steady


def _read_fields() -> list[Any]:
    """What the dashboard reads of each result: the API's result body (`api.schemas.ResultOut`, made
    from `protocol.records.ExerciseOutcome`) without the row's and the participant's ids, typed as
    the record types them (`range_of_motion` a dict), the movement match a number or None."""
    record = {f.name: f for f in record_fields(ExerciseOutcome)}
    shown = [name for name, info in ResultOut.model_fields.items() if not info.exclude]
    out: list[Any] = []
    for name in [*shown, *ResultOut.model_computed_fields]:
        if name in ("id", "participant_id"):
            continue
        f = record.get(name)  # None: computed by the API (the movement match)
        kind = float | None if f is None else f.type | None if f.optional else f.type
        out.append((name, kind) if f and not f.has_default else (name, kind, dataclasses.field(default=None)))
    return out


_ResultFields: Any = dataclasses.make_dataclass("ResultFields", _read_fields(), frozen=True)
RESULT_FIELDS = tuple(f.name for f in dataclasses.fields(_ResultFields))


class Result(_ResultFields):
    """One result as `GET /api/participants/{id}/results` returns it; `range_of_motion` is
    {"left": {"theta2": [lo, hi] | None, ...}, "right": ...} in degrees, `movement_match` 0..100
    (docs/templates.md)."""

    @classmethod
    def from_api(cls, row: dict) -> Result:
        return _READ.validate_python(row)


_READ = TypeAdapter(Result)


def attended_days(results: list[Result]) -> set[date]:
    return {r.ended_at.date() for r in results}


def week_start(day: date) -> date:
    return day - timedelta(days=day.weekday())


def weekly_attendance(results: list[Result], today: date, weeks: int = 8) -> list[tuple[date, int]]:
    """(Monday, days attended that week) for the last `weeks` weeks, oldest first."""
    days = attended_days(results)
    this_week = week_start(today)
    out = []
    for back in range(weeks - 1, -1, -1):
        monday = this_week - timedelta(weeks=back)
        out.append((monday, sum(1 for d in days if monday <= d < monday + timedelta(days=7))))
    return out


def trend(results: list[Result]) -> str:
    """'improving' | 'steady' | 'declining' | 'unknown': the best repetition of the latest sessions
    against the sessions before them, per exercise relative to its own level (scales differ)."""
    changes = []
    for points in _session_bests(results).values():
        bests = [v for _, v in points]
        if len(bests) < 2 * TREND_SESSIONS:
            continue
        before = fmean(bests[-2 * TREND_SESSIONS : -TREND_SESSIONS])
        latest = fmean(bests[-TREND_SESSIONS:])
        if before > 0:
            changes.append((latest - before) / before)
    if not changes:
        return "unknown"
    change = fmean(changes)
    if change >= TREND_CHANGE:
        return "improving"
    if change <= -TREND_CHANGE:
        return "declining"
    return "steady"


def _session_bests(results: list[Result]) -> dict[str, list[tuple[datetime, float]]]:
    """Per exercise template, each session's best (highest) movement match at the session's last
    result, oldest first; the best repetition, as a caregiver asks "what can they still do"."""
    best: dict[tuple[str, int], tuple[datetime, float]] = {}
    for r in results:
        if r.movement_match is None:
            continue
        key = (r.template, r.session_id)
        t, v = best.get(key, (r.ended_at, r.movement_match))
        best[key] = (max(t, r.ended_at), max(v, r.movement_match))
    per_template: dict[str, list[tuple[datetime, float]]] = defaultdict(list)
    for (template, _), point in best.items():
        per_template[template].append(point)
    return {name: sorted(points) for name, points in sorted(per_template.items())}


def match_series(results: list[Result]) -> dict[str, list[tuple[datetime, float]]]:
    """Per exercise template, each session's best movement match over time; averaged per day (then per
    week, …) beyond MAX_POINTS, so that a page with thousands of sessions stays fast."""
    return {name: _thin(points) for name, points in _session_bests(results).items()}


Bounds = tuple[float, float]


def session_ranges(results: list[Result]) -> list[tuple[datetime, dict[str, dict[str, Bounds]]]]:
    """Per session (oldest first, at its last result): each arm's angles' [min, max] in degrees.

    A session's range of an angle is the widest among its exercises' best repetitions (one per
    exercise template, highest movement match, else lowest DTW): the best repetition, as in the
    match chart; the widest over templates,
    because each exercise moves other joints (an angle an exercise does not use hardly moves)."""
    best: dict[tuple[int, str], Result] = {}
    last: dict[int, datetime] = {}
    for r in results:
        ended: datetime = r.ended_at
        last[r.session_id] = max(last.get(r.session_id, ended), ended)
        if r.range_of_motion is None:
            continue
        key = (r.session_id, r.template)
        if key not in best or _better(r, best[key]):
            best[key] = r
    ranges: dict[int, dict[str, dict[str, Bounds]]] = {}
    for (session_id, _), r in sorted(best.items()):
        arms = ranges.setdefault(session_id, {arm: {} for arm in ARMS})
        for arm in ARMS:
            for angle in ANGLES:
                bounds = ((r.range_of_motion or {}).get(arm) or {}).get(angle)
                if bounds is None:
                    continue
                lo, hi = float(bounds[0]), float(bounds[1])
                old = arms[arm].get(angle)
                if old is None or hi - lo > old[1] - old[0]:
                    arms[arm][angle] = (lo, hi)
    return sorted(((last[s], arms) for s, arms in ranges.items()), key=lambda item: item[0])


def _better(a: Result, b: Result) -> bool:
    if a.movement_match is not None or b.movement_match is not None:
        return (a.movement_match or -1.0) > (b.movement_match or -1.0)
    return a.dtw_score < b.dtw_score


def range_series(
    ranges: list[tuple[datetime, dict[str, dict[str, Bounds]]]], arm: str
) -> dict[str, list[tuple[datetime, float]]]:
    """Per angle of one arm, each session's span (max − min, degrees) over time, thinned like
    the match series; angles never measured are left out."""
    out = {}
    for angle in ANGLES:
        points = [(t, arms[arm][angle][1] - arms[arm][angle][0]) for t, arms in ranges if angle in arms[arm]]
        if points:
            out[angle] = _thin(points)
    return out


def _thin(points: list[tuple[datetime, float]]) -> list[tuple[datetime, float]]:
    """Means over buckets of 1 day, then 1, 2, 4, … weeks, until at most MAX_POINTS remain."""
    days = 1
    while len(points) > MAX_POINTS:
        groups: dict[int, list[tuple[datetime, float]]] = defaultdict(list)
        for t, v in points:
            groups[t.date().toordinal() // days].append((t, v))
        points = [(g[len(g) // 2][0], fmean(v for _, v in g)) for _, g in sorted(groups.items())]
        days = 7 if days == 1 else days * 2
    return points

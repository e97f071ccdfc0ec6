"""The dashboard's arithmetic and texts without a server: attendance, trend, chart thinning, the
SVG chart's escaping, and the English / Japanese catalogues having the same keys as the pages use."""

from __future__ import annotations

import re
from datetime import UTC, date, datetime, timedelta
from pathlib import Path

from server.dashboard import charts
from server.dashboard import participant_stats as stats
from server.dashboard.i18n import catalogue, error_text, translator

T0 = datetime(2026, 11, 2, 10, tzinfo=UTC)  # a Monday


def result(
    session: int, when: datetime, match: float | None, template: str = "pose1", dtw: float = 50.0
) -> stats.Result:
    return stats.Result(
        session_id=session,
        template=template,
        dtw_score=dtw,
        pose_accuracy=None,
        duration_s=4.0,
        frames=120,
        started_at=when - timedelta(seconds=4),
        ended_at=when,
        movement_match=match,
    )


def test_weekly_attendance_counts_days_not_sessions() -> None:
    rows = [
        result(1, T0, 5),
        result(2, T0 + timedelta(hours=2), 5),
        result(3, T0 + timedelta(days=2), 5),
        result(4, T0 + timedelta(weeks=1), 5),
    ]
    weeks = stats.weekly_attendance(rows, today=(T0 + timedelta(weeks=1, days=3)).date(), weeks=3)
    assert weeks == [(date(2026, 10, 26), 0), (date(2026, 11, 2), 2), (date(2026, 11, 9), 1)]


def test_trend_uses_each_sessions_best_repetition_and_a_higher_match_is_better() -> None:
    rising = [
        r
        for i in range(6)
        for r in (
            result(i, T0 + timedelta(days=i), 10.0),  # a weak repetition
            result(i, T0 + timedelta(days=i, seconds=5), 40.0 + 5 * i),
        )
    ]
    assert stats.trend(rising) == "improving"
    falling = [result(i, T0 + timedelta(days=i), 70.0 - 5 * i) for i in range(6)]
    assert stats.trend(falling) == "declining"
    flat = [result(i, T0 + timedelta(days=i), 50.0 + (i % 2) * 0.5) for i in range(6)]
    assert stats.trend(flat) == "steady"
    assert stats.trend(rising[:10]) == "unknown"  # five sessions are not enough
    series = stats.match_series(rising)["pose1"]
    assert [v for _, v in series] == [40.0 + 5 * i for i in range(6)]
    old = [result(i, T0 + timedelta(days=i), None, dtw=40.0 + i) for i in range(6)]  # stored before the match
    assert stats.match_series(old) == {} and stats.trend(old) == "unknown"


def test_thousands_of_points_are_thinned_below_the_limit() -> None:
    rows = [result(i, T0 - timedelta(hours=7 * i), float(i % 10)) for i in range(5000)]
    series = stats.match_series(rows)["pose1"]
    assert 0 < len(series) <= stats.MAX_POINTS
    assert [t for t, _ in series] == sorted(t for t, _ in series)


def test_chart_escapes_series_names_and_exposes_values() -> None:
    svg = str(
        charts.line_chart(
            {"<b>x</b>": [(T0, 1.0), (T0 + timedelta(days=3), 2.5)]}, title="A & B", y_label="<y>", chart_id="c"
        )
    )
    assert "<b>x</b>" not in svg and "&lt;b&gt;x&lt;/b&gt;" in svg and "A &amp; B" in svg
    assert re.findall(r'data-value="([\d.]+)"', svg) == ["1.0000", "2.5000"]
    calendar = str(charts.calendar({T0.date()}, T0.date() + timedelta(days=1), list("MTWTFSS"), "went"))
    assert calendar.count('class="day attended"') == 1


def test_catalogues_have_the_same_keys_and_every_key_the_pages_use() -> None:
    en, ja = catalogue("en"), catalogue("ja")
    assert set(en) == set(ja)
    assert all(sorted(re.findall(r"{\w+}", en[k])) == sorted(re.findall(r"{\w+}", ja[k])) for k in en)
    root = Path(stats.__file__).parent
    used = set()
    for path in [*root.glob("templates/*.html"), *root.glob("*.py")]:
        used |= set(re.findall(r"""\bt\(\s*["']([a-z_]+(?:\.[a-z_]+)+)["']""", path.read_text(encoding="utf-8")))
    built = {f"trend.{k}" for k in ("improving", "steady", "declining", "unknown")} | {
        "sessions.status.open",
        "sessions.status.ended",
        "game.exercise",
    }  # keys made from values
    assert len(used) > 50 and used | built <= set(en), (used | built) - set(en)
    t = translator("ja")
    assert error_text(t, "forbidden") == ja["error.forbidden"]
    assert error_text(t, "some_new_code") == ja["error.unexpected"]

"""The caregiver's pages: their participants at a glance, one participant's charts and latest
sessions, and the CSV export of that participant's results."""

import csv
import io
from datetime import UTC, datetime

from fastapi import APIRouter
from fastapi.responses import RedirectResponse, Response

from server.dashboard import charts
from server.dashboard import participant_stats as stats
from server.dashboard.context import PREFIX, Page, page

router = APIRouter(prefix=PREFIX, include_in_schema=False)
SESSIONS_PER_PAGE = 10
CSV_COLUMNS = ("session_id", "template", "started_at", "ended_at", "dtw_score", "pose_accuracy",
               "duration_s", "frames")


async def _results(p: Page, participant_id: int) -> list[stats.Result]:
    rows = await p.api.get(f"/api/participants/{participant_id}/results")
    return [stats.Result.from_api(r) for r in rows]


@router.get("/")
@page
async def home(p: Page) -> Response:
    return RedirectResponse(f"{PREFIX}/participants", status_code=303)


@router.get("/participants")
@page
async def participants(p: Page) -> Response:
    today = datetime.now(UTC).date()
    people = []
    for person in await p.api.get("/api/participants"):
        results = await _results(p, person["id"])
        people.append({"person": person, "weeks": stats.weekly_attendance(results, today),
                       "trend": stats.trend(results), "count": len(results)})
    return p.render("participants.html", people=people)


@router.get("/participants/{participant_id}")
@page
async def participant(p: Page, participant_id: int, page_no: int = 1) -> Response:
    person = await p.api.get(f"/api/participants/{participant_id}")
    results = await _results(p, participant_id)
    today = datetime.now(UTC).date()
    paged = await p.api.get(f"/api/participants/{participant_id}/sessions",
                            params={"offset": (max(1, page_no) - 1) * SESSIONS_PER_PAGE, "limit": SESSIONS_PER_PAGE})
    pages = max(1, -(-paged["total"] // SESSIONS_PER_PAGE))
    if page_no > pages:  # past the end: show the last page
        return RedirectResponse(f"{PREFIX}/participants/{participant_id}?page_no={pages}", status_code=303)
    dtw_chart = None
    if results:
        dtw_chart = charts.line_chart(stats.dtw_series(results), title=p.t("participant.dtw_title"),
                                      y_label=p.t("participant.dtw_axis"), chart_id="dtw-chart")
    calendar = charts.calendar(stats.attended_days(results), today,
                               weekdays=p.t("calendar.weekdays").split(","),
                               attended_label=p.t("calendar.attended"))
    return p.render("participant.html", person=person, count=len(results), dtw_chart=dtw_chart,
                    calendar=calendar, trend=stats.trend(results), sessions=paged["sessions"],
                    page_no=max(1, page_no), pages=pages, weeks=stats.weekly_attendance(results, today))


@router.get("/participants/{participant_id}/results.csv")
@page
async def results_csv(p: Page, participant_id: int) -> Response:
    rows = await p.api.get(f"/api/participants/{participant_id}/results")
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\r\n")
    writer.writerow(CSV_COLUMNS)
    for row in rows:
        writer.writerow(["" if row[c] is None else row[c] for c in CSV_COLUMNS])
    return Response(out.getvalue(), media_type="text/csv; charset=utf-8", headers={
        "Content-Disposition": f'attachment; filename="participant-{participant_id}-results.csv"',
        "Cache-Control": "no-store"})

"""The caregiver's pages: their participants at a glance, one participant's charts, latest
sessions and notes (with the form to add one), and the CSV export of that participant's results."""

import csv
import io
from datetime import UTC, datetime

from fastapi import APIRouter
from fastapi.responses import RedirectResponse, Response

from server.dashboard import charts
from server.dashboard import participant_stats as stats
from server.dashboard.api_client import ApiError
from server.dashboard.context import PREFIX, Page, page

router = APIRouter(prefix=PREFIX, include_in_schema=False)
SESSIONS_PER_PAGE = 10
NOTES_SHOWN = 20
RANGES_SHOWN = 10  # latest sessions in the range-of-motion table (the charts' text alternative)
NOTE_MAX = 2000  # as the API's NoteIn
CSV_FIRST = ("session_id", "template", "started_at", "ended_at")  # which exercise and when, then its measures
CSV_COLUMNS = CSV_FIRST + tuple(c for c in stats.RESULT_FIELDS if c not in CSV_FIRST and c != "range_of_motion")
RANGE_COLUMNS = tuple(
    f"{arm}_{angle}_{bound}" for arm in stats.ARMS for angle in stats.ANGLES for bound in ("min", "max")
)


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
        people.append(
            {
                "person": person,
                "weeks": stats.weekly_attendance(results, today),
                "trend": stats.trend(results),
                "count": len(results),
            }
        )
    return p.render("participants.html", people=people)


def _range_charts(p: Page, results: list[stats.Result]) -> tuple[dict, list]:
    """One chart per arm (span of θ2–θ4 per session) and the latest sessions' ranges as a table."""
    ranges = stats.session_ranges(results)
    names = {angle: p.t(f"angle.{angle}") for angle in stats.ANGLES}
    drawn = {}
    for arm in stats.ARMS:
        series = {names[a]: pts for a, pts in stats.range_series(ranges, arm).items()}
        if series:
            drawn[arm] = charts.line_chart(
                series, title=_arm_names(p)[arm], y_label=p.t("participant.rom_axis"), chart_id=f"rom-{arm}"
            )
    return drawn, ranges[::-1][:RANGES_SHOWN]


def _arm_names(p: Page) -> dict[str, str]:
    return {"left": p.t("participant.rom_left"), "right": p.t("participant.rom_right")}


async def _participant_page(
    p: Page, participant_id: int, page_no: int, status: int = 200, note_error: str | None = None, note_text: str = ""
) -> Response:
    person = await p.api.get(f"/api/participants/{participant_id}")
    results = await _results(p, participant_id)
    today = datetime.now(UTC).date()
    paged = await p.api.get(
        f"/api/participants/{participant_id}/sessions",
        params={"offset": (max(1, page_no) - 1) * SESSIONS_PER_PAGE, "limit": SESSIONS_PER_PAGE},
    )
    pages = max(1, -(-paged["total"] // SESSIONS_PER_PAGE))
    if page_no > pages:  # past the end: show the last page
        return RedirectResponse(f"{PREFIX}/participants/{participant_id}?page_no={pages}", status_code=303)
    dtw_chart = None
    if series := stats.match_series(results):  # results stored before the movement match have none
        dtw_chart = charts.line_chart(
            series, title=p.t("participant.dtw_title"), y_label=p.t("participant.dtw_axis"), chart_id="dtw-chart"
        )
    rom_charts, latest_ranges = _range_charts(p, results)
    calendar = charts.calendar(
        stats.attended_days(results),
        today,
        weekdays=p.t("calendar.weekdays").split(","),
        attended_label=p.t("calendar.attended"),
    )
    notes = await p.api.get(f"/api/participants/{participant_id}/notes", params={"limit": NOTES_SHOWN})
    return p.render(
        "participant.html",
        status=status,
        person=person,
        count=len(results),
        dtw_chart=dtw_chart,
        rom_charts=rom_charts,
        latest_ranges=latest_ranges,
        arm_names=_arm_names(p),
        angles=stats.ANGLES,
        calendar=calendar,
        trend=stats.trend(results),
        sessions=paged["sessions"],
        page_no=max(1, page_no),
        pages=pages,
        weeks=stats.weekly_attendance(results, today),
        notes=notes,
        notes_shown=NOTES_SHOWN,
        note_error=note_error,
        note_text=note_text,
        note_max=NOTE_MAX,
    )


@router.get("/participants/{participant_id}")
@page
async def participant(p: Page, participant_id: int, page_no: int = 1) -> Response:
    return await _participant_page(p, participant_id, page_no)


@router.post("/participants/{participant_id}/notes")
@page
async def add_note(p: Page, participant_id: int) -> Response:
    """The notes form (protected like every dashboard form by the SameSite=Strict sign-in cookie)."""
    text = str((await p.request.form()).get("text", ""))
    try:
        await p.api.post(f"/api/participants/{participant_id}/notes", json={"text": text})
    except ApiError as exc:
        if exc.status != 422:
            raise
        key = "note.error.blank" if not text.strip() else "note.error.invalid"
        return await _participant_page(p, participant_id, 1, 422, key, text)
    return RedirectResponse(f"{PREFIX}/participants/{participant_id}#notes", status_code=303)


def _range_cells(row: dict) -> list:
    bounds = row.get("range_of_motion") or {}
    cells: list = []  # numbers from the API's JSON, or "" where none was measured
    for arm in stats.ARMS:
        for angle in stats.ANGLES:
            pair = (bounds.get(arm) or {}).get(angle)
            cells.extend(pair if pair is not None else ["", ""])
    return cells


@router.get("/participants/{participant_id}/results.csv")
@page
async def results_csv(p: Page, participant_id: int) -> Response:
    rows = await p.api.get(f"/api/participants/{participant_id}/results")
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\r\n")
    writer.writerow(CSV_COLUMNS + RANGE_COLUMNS)
    for row in rows:
        writer.writerow(["" if row[c] is None else row[c] for c in CSV_COLUMNS] + _range_cells(row))
    return Response(
        out.getvalue(),
        media_type="text/csv; charset=utf-8",
        headers={
            "Content-Disposition": f'attachment; filename="participant-{participant_id}-results.csv"',
            "Cache-Control": "no-store",
        },
    )

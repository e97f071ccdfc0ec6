"""Each stored record's fields are defined once (server/protocol/records.py): the table's columns,
the API's response bodies, the dashboard's result rows and the CSV columns are made from them, so
a field added to a record reaches all of them and none can list a field the record lacks."""

from __future__ import annotations

import dataclasses
from datetime import datetime

from sqlalchemy import Float, Integer, String
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from server.api import schemas
from server.api.visitors import VisitorDayOut
from server.dashboard import participant_pages, participant_stats
from server.db import models
from server.protocol.records import (
    BocciaEndOutcome,
    BocciaThrowOutcome,
    ExerciseOutcome,
    SessionSummaryRecord,
    SyncOutcome,
    VisitorCount,
    record_fields,
)

TABLES = {
    ExerciseOutcome: models.ExerciseResult,
    SyncOutcome: models.SyncResult,
    BocciaThrowOutcome: models.BocciaThrow,
    BocciaEndOutcome: models.BocciaEnd,
    SessionSummaryRecord: models.SessionSummary,
    VisitorCount: models.VisitorDay,
}
OWN = {SyncOutcome: {"id", "created_at"}, SessionSummaryRecord: set(), VisitorCount: {"id", "centre_id"}}


def names(record: type) -> list[str]:
    return [f.name for f in record_fields(record)]


def test_each_table_has_its_records_fields_and_only_the_rows_own_columns_besides() -> None:
    for record, table in TABLES.items():
        columns = table.__table__.c
        own = OWN.get(record, {"id"})
        assert set(columns.keys()) - own == set(names(record)), table.__tablename__
        for f in record_fields(record):
            assert columns[f.name].nullable == f.optional, (table.__tablename__, f.name)
    assert models.ExerciseResult.__table__.c.template.type.length == 100
    assert models.BocciaEnd.__table__.c.winner_side.type.length == 8


def test_the_api_bodies_are_the_records_fields_in_their_order() -> None:
    hidden = ("round", "reaction_time_s", "quality")  # game-only and the stored form of the match
    shown = [n for n, info in schemas.ResultOut.model_fields.items() if not info.exclude]
    assert shown == ["id", *(n for n in names(ExerciseOutcome) if n not in hidden)]
    assert list(schemas.BocciaThrowOut.model_fields) == ["id", *names(BocciaThrowOutcome)]
    assert list(schemas.BocciaEndOut.model_fields) == ["id", *names(BocciaEndOutcome)]
    assert schemas.BocciaEndOut.model_fields["winner_side"].description.startswith('"red" or "blue"')
    assert list(schemas.SummaryOut.model_fields) == names(SessionSummaryRecord)
    assert list(VisitorDayOut.model_fields) == names(VisitorCount)


def test_the_dashboard_and_the_csv_read_the_api_result_fields() -> None:
    api = [*schemas.ResultOut.model_fields, *schemas.ResultOut.model_computed_fields]
    read = [n for n in api if n not in ("id", "participant_id", "quality")]
    assert list(participant_stats.RESULT_FIELDS) == read
    assert sorted(participant_pages.CSV_COLUMNS) == sorted(n for n in read if n != "range_of_motion")


def test_a_new_field_of_a_record_becomes_a_column_and_an_api_field() -> None:
    @dataclasses.dataclass(frozen=True)
    class Sample:
        session_id: int
        label: str = dataclasses.field(metadata={"max_length": 30, "doc": "what it is"})
        height_m: float | None = None
        at: datetime | None = None

    class Base(DeclarativeBase):
        pass

    class Session(Base):
        __tablename__ = "sessions"
        id: Mapped[int] = mapped_column(primary_key=True)

    columns = models.record_columns(Sample, {"session_id": "sessions.id"}, indexed=("label",))

    class SampleRow(columns, Base):
        __tablename__ = "samples"
        id: Mapped[int] = mapped_column(primary_key=True)

    c = SampleRow.__table__.c
    assert isinstance(c.session_id.type, Integer) and not c.session_id.nullable
    assert [fk.target_fullname for fk in c.session_id.foreign_keys] == ["sessions.id"]
    assert isinstance(c.label.type, String) and c.label.type.length == 30 and c.label.index
    assert isinstance(c.height_m.type, Float) and c.height_m.nullable and c.at.type.timezone

    body = schemas.record_schema(Sample, omit=("at",))
    assert list(body.model_fields) == ["id", "session_id", "label", "height_m"]
    assert body.model_fields["label"].description == "what it is"
    assert body.model_fields["height_m"].default is None and body.model_fields["label"].is_required()

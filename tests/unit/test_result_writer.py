"""The session writer: in order, retried while the database is unreachable, refused writes dropped."""

import asyncio

from sqlalchemy.exc import IntegrityError, OperationalError

from server.realtime import result_writer
from server.realtime.result_writer import ResultWriter


def _unreachable() -> OperationalError:
    return OperationalError("INSERT", {}, ConnectionRefusedError("connection refused"))


def test_writes_are_kept_in_order_while_the_database_is_down(monkeypatch) -> None:
    monkeypatch.setattr(result_writer, "RETRY_FIRST_S", 0.01)
    stored, down = [], {"failures": 3}

    def write(name: str):
        async def run() -> None:
            if down["failures"]:
                down["failures"] -= 1
                raise _unreachable()
            stored.append(name)

        return run

    async def main() -> int:
        writer = ResultWriter("test")
        for name in ("a", "b", "c"):
            writer.put(name, write(name))
        return await writer.flush(5.0)

    assert asyncio.run(main()) == 0
    assert stored == ["a", "b", "c"] and down["failures"] == 0


def test_a_refused_write_is_dropped_and_the_next_goes_on() -> None:
    stored = []

    async def refused() -> None:
        raise IntegrityError("INSERT", {}, ValueError("duplicate key"))

    async def fine() -> None:
        stored.append("fine")

    async def main() -> int:
        writer = ResultWriter("test")
        writer.put("refused", refused)
        writer.put("fine", fine)
        return await writer.flush(5.0)

    assert asyncio.run(main()) == 0 and stored == ["fine"]


def test_flush_returns_what_is_still_waiting_for_the_database(monkeypatch) -> None:
    monkeypatch.setattr(result_writer, "RETRY_FIRST_S", 0.01)

    async def unreachable() -> None:
        raise _unreachable()

    async def main() -> int:
        writer = ResultWriter("test")
        writer.put("one", unreachable)
        writer.put("two", unreachable)
        return await writer.flush(0.2)

    assert asyncio.run(main()) == 2

"""The session hub: live sessions, their phones (camera feeds) and displays.

Capture input goes newest-only per camera (a message that is superseded before the estimation
thread gets to it is dropped and reported in the next ack), through one pipeline per player and
camera, to the session's room; the hub ticks the room at its fixed rate (`tick_hz`), and the
room's state and numbered events (every kind, the game's too) go to every display at the snapshot
rate. Finished exercises are written to the database as soon as the room reports them,
by the session's writer (`result_writer`), which estimation never waits for.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import secrets
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from typing import Any

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from server.db import results as results_db
from server.db import sessions as sessions_db
from server.db.participants import load_calibration, save_calibration
from server.db.sessions import SlotGrant
from server.games.registry import ROOM_FACTORIES
from server.games.room import PlayerInfo, PoseInput, Room
from server.protocol.errors import CloseCode, ErrorCode, message_for
from server.protocol.events import event_data
from server.protocol.messages import (
    Ack,
    Calibration,
    CameraLink,
    ErrorMessage,
    Feedback,
    JoinMessage,
    ProtocolError,
    Snapshot,
    skeleton,
)
from server.protocol.stream import FrameLine
from server.realtime.admission import AddressCaps
from server.realtime.connection import Connection
from server.realtime.estimation_lanes import Batch, EstimationLanes
from server.realtime.estimation_link import (
    FrameDetectors,
    PictureError,
    PipelineFactory,
    calibration_record,
    measures_from_record,
    warm_up,
)
from server.realtime.estimation_pool import EstimationPool, RemotePipeline
from server.realtime.event_stream import EventStream
from server.realtime.feeds import CameraFeed, CaptureInput
from server.realtime.heap import freeze_startup_heap
from server.realtime.join_guard import JoinGuard
from server.realtime.recorder import StreamRecorder
from server.realtime.result_writer import ResultWriter
from server.realtime.room_guard import GuardedRoom
from server.settings import Settings

log = logging.getLogger(__name__)
CALIBRATION_STEP = 0.1  # send a calibration prompt every 10 % of progress
GAME_OVER_END_S = 3.0  # a finished game's session ends this long after (its results reach the displays)
FLUSH_S = 10.0  # how long closing a session waits for its writes before it lets them retry on


def _feedback(item: CaptureInput, ev: Any, result: tuple[int, float] | None = None) -> Feedback:
    """The phone's result for one frame; the detector's skeleton only for pictures (a phone that
    sends keypoints drew them already, and this message goes out for every frame); `result`: the
    player's (repetitions, last movement match) so far."""
    ref = item.frame
    angles = None if ev.angles is None else np.asarray(ev.angles, dtype=float).tolist()
    keypoints = skeleton(getattr(ev, "keypoints", None)) if item.keypoints is None else None
    return Feedback(
        camera=ref.camera,
        frame=ref.frame,
        t=ref.t,
        status=ev.status,
        pose=ev.pose,
        pose_confidence=float(ev.pose_confidence),
        angles=angles,
        problem=ev.problem,
        keypoints=keypoints,
        repetitions=result[0] if result else None,
        match=result[1] if result else None,
    )


class LiveSession:
    """One live session: its phones' feeds, its room, its displays. The jobs are done by the parts
    it holds — estimation lanes (`estimation_lanes`), the numbered event stream (`event_stream`),
    the result writer (`result_writer`), the room (`server.games`); here they are joined up: joins
    and leaves, the room's clock and the snapshots, the room's outputs to the writer."""

    def __init__(
        self,
        hub: SessionHub,
        session_id: int,
        game: str,
        template: str | None,
        seed: int,
        players: dict[int, PlayerInfo],
        options: dict | None = None,
    ) -> None:
        self.hub = hub
        self.id = session_id
        self.game = game
        self.template = template
        self.seed = seed
        self.players = players
        self.options = options
        self.writer = ResultWriter(f"session {session_id}")
        self.room = GuardedRoom(hub.make_room(self), session_id, self._game_failed)
        self.feeds: dict[tuple[int, str], CameraFeed] = {}
        self.displays: dict[Connection, int] = {}  # display -> last event seq sent to it
        self.events = EventStream(hub.settings.event_buffer)
        self.results: dict[int, tuple[int, float]] = {}  # slot -> (repetitions, last match): the phone shows it
        self.snapshot_seq = 0
        self.joined: set[int] = set()
        loop = asyncio.get_running_loop()
        self._t0 = loop.time()
        self._closed = False
        self._game_state: dict = {}
        self._game_over = False
        self._idle_epoch = 0
        self._closer: asyncio.Task | None = None  # the close a failed game started
        self.lanes = EstimationLanes(session_id, self.feeds, hub.executor, hub.detectors, self._delivered)
        self._tasks = [asyncio.create_task(self.lanes.run()), asyncio.create_task(self._clock_loop())]
        for task in self._tasks:
            task.add_done_callback(self._loop_ended)

    def now(self) -> float:
        return asyncio.get_running_loop().time() - self._t0

    def _loop_ended(self, task: asyncio.Task) -> None:
        """A session loop must only end with the session: a crash ends the game cleanly."""
        if task.cancelled() or task.exception() is None:
            return
        log.error(
            "session %s: %s crashed", self.id, getattr(task.get_coro(), "__name__", "a loop"), exc_info=task.exception()
        )
        self._game_failed()

    def _game_failed(self) -> None:
        """The room (or a session loop) failed: end this game, keep what it stored; the
        server's other sessions go on."""
        if not self._closed:
            self._closer = asyncio.get_running_loop().create_task(self.close(ended=True, error=ErrorCode.GAME_FAILED))

    # ---- phones --------------------------------------------------------------------------
    def _slot_feeds(self, slot: int) -> list[CameraFeed]:
        return [f for (s, _), f in self.feeds.items() if s == slot]

    async def join(self, grant: SlotGrant, msg: JoinMessage, conn: Connection) -> tuple[CameraFeed, bool]:
        if msg.player is not None and msg.player != grant.slot:
            raise ProtocolError(
                ErrorCode.WRONG_PLAYER, f"the code is for player {grant.slot}", msg.id, CloseCode.AUTH_FAILED
            )
        key = (grant.slot, msg.camera.id)
        feed = self.feeds.get(key)
        if feed is not None:
            token_ok = msg.resume_token is not None and secrets.compare_digest(msg.resume_token, feed.resume_token)
            if feed.conn is not None and not token_ok:
                raise ProtocolError(ErrorCode.SLOT_TAKEN, ref=msg.id, close_code=CloseCode.SLOT_TAKEN)
            if feed.conn is not None:
                old, feed.conn = feed.conn, None
                await old.close(
                    CloseCode.REPLACED,
                    ErrorMessage(code=ErrorCode.REPLACED, message=message_for(ErrorCode.REPLACED), fatal=True),
                )
            was_offline = not any(f.conn for f in self._slot_feeds(grant.slot))
            feed.conn = conn
            feed.disconnect_epoch += 1
            if was_offline:
                self.room.on_reconnect(grant.slot, self.now())
            self._after_room()
            return feed, True
        pipeline = await asyncio.get_running_loop().run_in_executor(
            self.hub.executor, self.hub.pipeline_factory, self.template, self.seed, msg.camera
        )
        stored = await self._stored_measures(grant.slot, pipeline)
        if key in self.feeds:  # another phone won the race while the pipeline was built
            raise ProtocolError(ErrorCode.SLOT_TAKEN, ref=msg.id, close_code=CloseCode.SLOT_TAKEN)
        recorder = None
        if self.hub.settings.record_dir is not None and grant.consent:
            recorder = StreamRecorder(self.hub.settings.record_dir, self.id, grant.slot, msg.camera)
        feed = CameraFeed(
            slot=grant.slot,
            camera=msg.camera,
            pipeline=pipeline,
            resume_token=secrets.token_urlsafe(18),
            conn=conn,
            primary=not self._slot_feeds(grant.slot),
            recorder=recorder,
            stored_source=stored,
        )
        self.feeds[key] = feed
        if grant.slot not in self.joined:
            self.joined.add(grant.slot)
            self.room.on_join(self.players[grant.slot], self.now())
        elif feed.primary:
            self.room.on_reconnect(grant.slot, self.now())
        self._after_room()
        self._idle_epoch += 1
        return feed, False

    def submit(self, feed: CameraFeed, item: CaptureInput, line: FrameLine | None = None) -> None:
        """Newest-only: a pending input not yet estimated is superseded (and reported)."""
        if feed.pending is not None:
            feed.dropped.append(feed.pending.frame.frame)
            feed.dropped_total += 1
        feed.pending = item
        feed.mode = "keypoints" if item.keypoints is not None else "pictures"
        if feed.recorder is not None and line is not None:
            try:
                feed.recorder.write(line)
            except OSError:  # e.g. a full disk: stop recording, never stop the session
                log.exception("recording stopped for %s", feed.recorder.path)
                feed.recorder = None
        self.lanes.wake()

    async def recalibrate(self, feed: CameraFeed) -> None:
        """Measure the player afresh. Tracking goes on meanwhile (lengths from the stream); the
        T-pose prompt is guidance: held, it replaces the estimate."""
        await asyncio.get_running_loop().run_in_executor(self.hub.executor, feed.pipeline.recalibrate)
        feed.last_prompt = -1.0
        feed.calibration_saved = False
        if feed.conn is not None:
            feed.last_prompt = 0.0
            feed.conn.send(
                Calibration(prompt="t_pose", progress=0.0, message="Stand with both arms stretched out to the sides.")
            )

    def disconnected(self, feed: CameraFeed, conn: Connection) -> None:
        """The phone's socket closed: keep its place for the grace period."""
        if feed.conn is not conn:
            return  # already replaced by a resumed connection
        feed.conn = None
        feed.pending = None
        feed.disconnect_epoch += 1
        if not any(f.conn for f in self._slot_feeds(feed.slot)):
            self.room.on_disconnect(feed.slot, self.now())
        epoch = feed.disconnect_epoch
        asyncio.get_running_loop().call_later(
            self.hub.settings.grace_s, lambda: asyncio.ensure_future(self._expire(feed, epoch))
        )
        self._check_idle()

    async def _expire(self, feed: CameraFeed, epoch: int) -> None:
        if self._closed or feed.conn is not None or feed.disconnect_epoch != epoch:
            return
        await self.remove_feed(feed)

    async def remove_feed(self, feed: CameraFeed) -> None:
        """The phone left for good: score the exercise if it was the player's last camera."""
        key = (feed.slot, feed.camera.id)
        if self.feeds.get(key) is not feed:
            return
        others = [f for f in self._slot_feeds(feed.slot) if f is not feed]
        if not others:
            self.room.on_leave(feed.slot, self.now())
            self.joined.discard(feed.slot)  # joining again starts the player afresh
        elif feed.primary:
            others[0].primary = True
        del self.feeds[key]
        if feed.recorder is not None:
            feed.recorder.close()
        if isinstance(feed.pipeline, RemotePipeline):
            await asyncio.get_running_loop().run_in_executor(self.hub.executor, feed.pipeline.close)
        self._after_room()
        self._check_idle()

    async def _stored_measures(self, slot: int, pipeline: Any) -> str | None:
        """Give a joining player's pipeline their stored body measures (the limb lengths start
        from the person's own proportions); returns the stored record's source. A database that
        cannot be read leaves the population's proportions: never a failed join."""
        try:
            record = await asyncio.to_thread(self.hub.with_db, load_calibration, self.players[slot].participant_id)
            measures = measures_from_record(record)
            if measures is not None:
                await asyncio.get_running_loop().run_in_executor(self.hub.executor, pipeline.use_measures, measures)
                return str(record.get("source", "tpose"))
        except Exception:  # degrade to the proportions: the session goes on
            log.exception("stored body measures of slot %s not loaded", slot)
        return None

    async def _save_calibration(self, feed: CameraFeed, at_end: bool = False) -> None:
        """Store the body lengths a player's stream measured: a T-pose as soon as it completes;
        at the session's end the limbs measured from movement, unless a T-pose is stored."""
        measured = await asyncio.get_running_loop().run_in_executor(self.hub.executor, lambda: feed.pipeline.measured)
        if measured is None:
            return
        calibration, source = measured
        if at_end and source != "tpose" and feed.stored_source == "tpose":
            return
        await asyncio.to_thread(
            self.hub.with_db,
            save_calibration,
            self.players[feed.slot].participant_id,
            calibration_record(calibration, feed.camera, source),
        )

    def _delivered(self, batch: Batch, events: list[Any]) -> None:
        now = self.now()
        for (feed, item), ev in zip(batch, events, strict=True):
            self._deliver(feed, item, ev, now)
        self._after_room()

    def _deliver(self, feed: CameraFeed, item: CaptureInput, ev: Any, now: float) -> None:
        conn = feed.conn
        if conn is not None:
            conn.send(
                Ack(
                    ref=item.ref,
                    camera=item.frame.camera,
                    frame=item.frame.frame,
                    dropped=feed.dropped,
                    dropped_total=feed.dropped_total,
                )
            )
        feed.dropped = []
        if isinstance(ev, Exception):
            if conn is not None:
                code = ErrorCode.FRAME_UNREADABLE if isinstance(ev, PictureError) else ErrorCode.ESTIMATION_FAILED
                detail = f"{ev.code}: {ev}" if isinstance(ev, PictureError) else type(ev).__name__
                conn.send(ErrorMessage(code=code, message=message_for(code), detail=detail, ref=item.ref))
            return
        if conn is not None:
            self._prompt(feed, conn, ev)
            conn.send(_feedback(item, ev, self.results.get(feed.slot)))
        if feed.primary and (feed.slot, feed.camera.id) in self.feeds:
            self.room.on_pose(PoseInput(feed.slot, item.frame, ev), now)
            if (
                getattr(ev, "body_source", "tpose") == "tpose"
                and ev.status == "tracking"
                and not feed.calibration_saved
            ):
                feed.calibration_saved = True
                self.writer.put(f"the calibration of slot {feed.slot}", lambda: self._save_calibration(feed))

    def _prompt(self, feed: CameraFeed, conn: Connection, ev: Any) -> None:
        progress = float(ev.calibration_progress)
        if ev.status == "calibrating" and (feed.last_prompt < 0 or progress - feed.last_prompt >= CALIBRATION_STEP):
            feed.last_prompt = progress
            conn.send(
                Calibration(
                    prompt="t_pose",
                    progress=min(max(progress, 0.0), 1.0),
                    message="Stand with both arms stretched out to the sides.",
                )
            )
        elif ev.status == "tracking" and 0 <= feed.last_prompt < 1.0:
            feed.last_prompt = 1.0
            conn.send(Calibration(prompt="done", progress=1.0, message="Thank you! Calibration is done."))

    def _after_room(self) -> None:
        """Number the room's new events; hand its outcomes to the writer."""
        out = self.room.drain()
        for kind, slot, data in out.events:
            if kind == "exercise_result" and slot is not None and isinstance(data.get("quality"), float):
                done = self.results.get(slot, (0, 0.0))[0] + 1
                self.results[slot] = (done, round(100.0 * data["quality"], 1))
            self.events.add(kind, slot, data)
        for outcome in out.outcomes:
            self.writer.put(
                f"a {type(outcome).__name__}",
                partial(asyncio.to_thread, self.hub.with_db, results_db.record_result, outcome),
            )

    # ---- displays --------------------------------------------------------------------------
    def subscribe(self, conn: Connection, last_seq: int | None) -> int:
        """Add a display; returns how many buffered events it will be sent again."""
        cursor = self.events.cursor(last_seq)
        self.displays[conn] = cursor
        self._idle_epoch += 1
        return len(self.events.since(cursor))

    def unsubscribe(self, conn: Connection) -> None:
        self.displays.pop(conn, None)
        self._check_idle()

    def _broadcast(self, final: bool = False) -> None:
        self.snapshot_seq += 1
        now = self.now()
        players, game_state = self.room.state(now)
        self._game_state = game_state
        players = [p.model_copy(update={"cameras": self._camera_links(p.slot)}) for p in players]
        rendered: dict[int, str] = {}
        for conn, cursor in list(self.displays.items()):
            if conn.closed or (conn.backlog and not final):
                # A display still sending its last snapshot gets the next one instead (newest
                # state, and every event since its cursor): snapshots never pile up.
                continue
            if cursor not in rendered:
                events = self.events.since(cursor)
                rendered[cursor] = Snapshot(
                    session=self.id,
                    seq=self.snapshot_seq,
                    t=now,
                    game=self.game,
                    players=players,
                    game_state=game_state,
                    events=events,
                ).model_dump_json()
            conn.send(rendered[cursor])
            self.displays[conn] = self.events.seq

    def _camera_links(self, slot: int) -> list[CameraLink]:
        return [
            CameraLink(id=f.camera.id, primary=f.primary, connected=f.conn is not None, mode=f.mode)  # type: ignore[arg-type]
            for f in self._slot_feeds(slot)
        ]

    async def _clock_loop(self) -> None:
        """The session's clock: the room's tick at its fixed rate (its time goes on without input,
        watched or not), and a snapshot to the displays at the snapshot rate."""
        loop = asyncio.get_running_loop()
        tick_period = 1.0 / float(getattr(self.room, "tick_hz", 30.0))
        snap_period = 1.0 / self.hub.settings.snapshot_hz
        next_tick = next_snap = loop.time()
        while not self._closed:
            await asyncio.sleep(max(0.0, min(next_tick, next_snap) - loop.time()))
            t = loop.time()
            if t >= next_tick:
                next_tick = max(next_tick + tick_period, t)  # fell behind (e.g. suspended): no burst
                self.room.tick(self.now())
                self._after_room()
            if t < next_snap:
                continue
            next_snap = max(next_snap + snap_period, t)
            if self.displays:
                self._broadcast()
            else:
                self._game_state = self.room.state(self.now())[1]
            if self._game_state.get("phase") == "finished" and not self._game_over:
                self._game_over = True  # the session is over with its game: late phones are refused
                loop.call_later(GAME_OVER_END_S, lambda: asyncio.ensure_future(self.hub.end(self.id)))

    # ---- lifecycle -------------------------------------------------------------------------
    def _check_idle(self) -> None:
        if any(f.conn for f in self.feeds.values()) or self.displays:
            return
        self._idle_epoch += 1
        epoch = self._idle_epoch
        asyncio.get_running_loop().call_later(
            self.hub.settings.grace_s * 2, lambda: asyncio.ensure_future(self._dispose_if_idle(epoch))
        )

    async def _dispose_if_idle(self, epoch: int) -> None:
        if (
            not self._closed
            and epoch == self._idle_epoch
            and not self.displays
            and not any(f.conn for f in self.feeds.values())
        ):
            await self.close(ended=False)

    async def close(
        self, ended: bool, code: int = CloseCode.SESSION_ENDED, error: ErrorCode = ErrorCode.SESSION_ENDED
    ) -> None:
        """Score what is in progress, store it, tell the displays, close every socket."""
        if self._closed:
            return
        self._closed = True
        self.lanes.close()
        self.hub.live.pop(self.id, None)
        self.room.dispose(self.now())
        self._after_room()
        if ended:
            if error == ErrorCode.SESSION_ENDED:
                self.room_event("session_ended")
            else:
                self.room_event("session_ended", reason=error.value)
        for feed in self.feeds.values():
            if feed.primary and not feed.calibration_saved:
                self.writer.put(
                    f"the body measures of slot {feed.slot}", partial(self._save_calibration, feed, at_end=True)
                )
        await self.writer.flush(FLUSH_S)
        self._broadcast(final=True)
        final = ErrorMessage(code=error, message=message_for(error), fatal=True)
        conns = [f.conn for f in self.feeds.values() if f.conn] + list(self.displays)
        await asyncio.gather(*(c.close(code, final) for c in conns), return_exceptions=True)
        loop = asyncio.get_running_loop()
        for feed in self.feeds.values():
            if feed.recorder is not None:
                feed.recorder.close()
            if isinstance(feed.pipeline, RemotePipeline):
                with contextlib.suppress(Exception):
                    await loop.run_in_executor(self.hub.executor, feed.pipeline.close)
        for task in self._tasks:
            task.cancel()
        await asyncio.to_thread(self.hub.with_db, results_db.write_summary, self.id, len(self.joined), self.now())
        if ended:
            await asyncio.to_thread(self.hub.with_db, sessions_db.mark_ended, self.id)

    def room_event(self, kind: str, slot: int | None = None, **data: Any) -> None:
        self.events.add(kind, slot, event_data(kind, data))


GAMES = ROOM_FACTORIES
RoomFactory = Callable[[Any], Room]  # a LiveSession in, the session's room out


class SessionHub:
    """All live sessions of this server process."""

    def __init__(
        self,
        settings: Settings,
        sessions: sessionmaker[Session],
        pipeline_factory: PipelineFactory,
        detectors: FrameDetectors | None = None,
        games: dict[str, RoomFactory] | None = None,
    ) -> None:
        self.settings = settings
        self.sessions = sessions
        self.pipeline_factory = pipeline_factory
        self.detectors = detectors or FrameDetectors()
        self.games = games or GAMES
        self.live: dict[int, LiveSession] = {}
        self.join_guard = JoinGuard(settings.join_failures_per_minute)
        self.sockets = AddressCaps(settings)  # /ws/* sockets per client address
        # One estimation thread; with worker processes, one thread per worker talks to it.
        self.executor = ThreadPoolExecutor(
            max_workers=max(1, settings.estimation_processes), thread_name_prefix="estimation"
        )
        self.pool: EstimationPool | None = None
        self._lock = asyncio.Lock()

    async def start(self) -> None:
        """Start the estimation workers (if any) and warm the estimator up."""
        loop = asyncio.get_running_loop()
        processes = self.settings.estimation_processes
        if processes > 0:
            self.pool = await asyncio.to_thread(EstimationPool, processes, self.pipeline_factory)
            self.pipeline_factory = self.pool.factory
        else:
            try:
                await loop.run_in_executor(self.executor, warm_up, self.pipeline_factory)
            except Exception:  # the REST API still works; joining phones get the error
                log.exception("the estimator could not be warmed up")
        freeze_startup_heap()

    def with_db(self, fn: Callable[..., Any], *args: Any) -> Any:
        with self.sessions() as db:
            return fn(db, *args)

    def make_room(self, live: LiveSession) -> Room:
        return self.games[live.game](live)

    async def get(self, session_id: int) -> LiveSession | None:
        """The live session, started from the database on first use; None if it has ended."""
        async with self._lock:
            live = self.live.get(session_id)
            if live is not None:
                return live
            row = await asyncio.to_thread(self.with_db, sessions_db.load_session, session_id)
            if row is None or row.status == "ended":
                return None
            players = {p.slot: PlayerInfo(p.slot, p.participant_id, p.participant.display_name) for p in row.players}
            live = LiveSession(self, row.id, row.game, row.template, row.seed, players, row.options)
            self.live[session_id] = live
            return live

    def pause(self, session_id: int, paused: bool) -> str:
        """Staff pause or resume a live game: "ok", "not_live" or "not_pausable"."""
        live = self.live.get(session_id)
        if live is None:
            return "not_live"
        action = getattr(live.room, "pause" if paused else "resume", None)
        if action is None:
            return "not_pausable"
        action(live.now())
        return "ok"

    async def end(self, session_id: int) -> bool:
        live = self.live.get(session_id)
        if live is None:
            return False
        await live.close(ended=True)
        return True

    async def shutdown(self) -> None:
        """Close every live session (idempotent: uvicorn's shutdown and the lifespan both call)."""
        for live in list(self.live.values()):
            with contextlib.suppress(Exception):
                await live.close(ended=False, code=CloseCode.GOING_AWAY, error=ErrorCode.SERVER_SHUTDOWN)
        if self.pool is not None:
            await asyncio.to_thread(self.pool.close)
            self.pool = None
        self.executor.shutdown(wait=True, cancel_futures=True)

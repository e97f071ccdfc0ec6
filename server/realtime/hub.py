"""The session hub: live sessions, their phones (camera feeds) and displays.

Capture input goes newest-only per camera (a message that is superseded before the estimation
thread gets to it is dropped and reported in the next ack), through one pipeline per player and
camera, to the session's room; the room's state and numbered events go to every display at the
snapshot rate. Finished exercises are written to the database as soon as the room reports them,
by the session's writer (`result_writer`), which estimation never waits for.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import secrets
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from server.db import results as results_db
from server.db import sessions as sessions_db
from server.db.participants import load_calibration, save_calibration
from server.db.sessions import SlotGrant
from server.estimation.templates import load_template
from server.games.registry import ROOM_FACTORIES
from server.protocol.errors import CloseCode, ErrorCode, message_for
from server.protocol.messages import (
    Ack,
    Calibration,
    CameraLink,
    ErrorMessage,
    Feedback,
    FrameRef,
    JoinMessage,
    ProtocolError,
    RoomEvent,
    Snapshot,
    skeleton,
)
from server.protocol.stream import CameraInfo, FrameLine
from server.realtime.admission import AddressCaps
from server.realtime.connection import Connection
from server.realtime.estimation_link import (
    FrameDetectors,
    PictureError,
    Pipeline,
    PipelineFactory,
    calibration_record,
    detect_people,
    measures_from_record,
    warm_up,
)
from server.realtime.estimation_pool import EstimationPool, RemotePipeline
from server.realtime.exercise_room import ExerciseRoom
from server.realtime.heap import freeze_startup_heap
from server.realtime.phone_clock import PhoneClock
from server.realtime.recorder import StreamRecorder
from server.realtime.result_writer import ResultWriter
from server.realtime.room import PlayerInfo, PoseInput, Room
from server.realtime.room_guard import GuardedRoom
from server.settings import Settings

log = logging.getLogger(__name__)
NO_PERSON = np.full((17, 3), np.nan)
CALIBRATION_STEP = 0.1  # send a calibration prompt every 10 % of progress
GAME_OVER_END_S = 3.0  # a finished game's session ends this long after (its results reach the displays)
FLUSH_S = 10.0  # how long closing a session waits for its writes before it lets them retry on


def choose_person(people: list[np.ndarray]) -> np.ndarray:
    """The player is the person with most usable joints (finite and confident); none -> NaNs."""
    if not people:
        return NO_PERSON
    if len(people) == 1:
        return people[0]
    usable = [int((np.isfinite(p).all(axis=1) & (np.nan_to_num(p[:, 2]) >= 0.3)).sum())
              for p in people]
    return people[int(np.argmax(usable))]


@dataclass
class CaptureInput:
    ref: str | None
    frame: FrameRef
    keypoints: np.ndarray | None = None  # (17, 3), or None when `jpeg` is to be detected first
    jpeg: bytes | None = None


@dataclass
class CameraFeed:
    """One phone's place: a player slot and camera, its pipeline, its newest pending input."""

    slot: int
    camera: CameraInfo
    pipeline: Pipeline
    resume_token: str
    conn: Connection | None
    primary: bool
    recorder: StreamRecorder | None = None
    pending: CaptureInput | None = None
    dropped: list[int] = field(default_factory=list)
    dropped_total: int = 0
    disconnect_epoch: int = 0
    last_prompt: float = -1.0
    detector: Any = None  # this stream's picture detector, made on its first picture
    calibration_saved: bool = False
    stored_source: str | None = None  # the source of the calibration stored at join, if any
    mode: str | None = None  # "keypoints" | "pictures": what the phone last sent
    clock: PhoneClock = field(default_factory=PhoneClock)  # its timestamps without clock jumps


def _feedback(item: CaptureInput, ev: Any, result: tuple[int, float] | None = None) -> Feedback:
    """The phone's result for one frame; the detector's skeleton only for pictures (a phone that
    sends keypoints drew them already, and this message goes out for every frame); `result`: the
    player's (repetitions, last movement match) so far."""
    ref = item.frame
    angles = None if ev.angles is None else np.asarray(ev.angles, dtype=float).tolist()
    keypoints = skeleton(getattr(ev, "keypoints", None)) if item.keypoints is None else None
    return Feedback(camera=ref.camera, frame=ref.frame, t=ref.t, status=ev.status, pose=ev.pose,
                    pose_confidence=float(ev.pose_confidence), angles=angles, problem=ev.problem,
                    keypoints=keypoints, repetitions=result[0] if result else None,
                    match=result[1] if result else None)


class LiveSession:
    def __init__(self, hub: SessionHub, session_id: int, game: str, template: str | None,
                 seed: int, players: dict[int, PlayerInfo], options: dict | None = None) -> None:
        self.hub = hub
        self.id = session_id
        self.game = game
        self.template = template
        self.seed = seed
        self.players = players
        self.options = options
        self.writer = ResultWriter(f"session {session_id}")
        self.room: Room = GuardedRoom(hub.make_room(self), session_id, self._game_failed)
        self.feeds: dict[tuple[int, str], CameraFeed] = {}
        self.displays: dict[Connection, int] = {}  # display -> last event seq sent to it
        self.events: deque[RoomEvent] = deque(maxlen=hub.settings.event_buffer)
        self.event_seq = 0
        self.results: dict[int, tuple[int, float]] = {}  # slot -> (repetitions, last match): the phone shows it
        self.snapshot_seq = 0
        self.joined: set[int] = set()
        loop = asyncio.get_running_loop()
        self._t0 = loop.time()
        self._wake = asyncio.Event()
        self._closed = False
        self._game_state: dict = {}
        self._game_over = False
        self._idle_epoch = 0
        self._lane_tasks: set[asyncio.Task] = set()
        self._closer: asyncio.Task | None = None  # the close a failed game started
        self._tasks = [asyncio.create_task(self._estimate_loop()),
                       asyncio.create_task(self._snapshot_loop())]
        for task in self._tasks:
            task.add_done_callback(self._loop_ended)

    def now(self) -> float:
        return asyncio.get_running_loop().time() - self._t0

    def _loop_ended(self, task: asyncio.Task) -> None:
        """A session loop must only end with the session: a crash ends the game cleanly."""
        if task.cancelled() or task.exception() is None:
            return
        log.error("session %s: %s crashed", self.id, task.get_coro().__name__,
                  exc_info=task.exception())
        self._game_failed()

    def _game_failed(self) -> None:
        """The room (or a session loop) failed: end this game, keep what it stored; the
        server's other sessions go on."""
        if not self._closed:
            self._closer = asyncio.get_running_loop().create_task(self.close(
                ended=True, error=ErrorCode.GAME_FAILED))

    # ---- phones --------------------------------------------------------------------------
    def _slot_feeds(self, slot: int) -> list[CameraFeed]:
        return [f for (s, _), f in self.feeds.items() if s == slot]

    async def join(self, grant: SlotGrant, msg: JoinMessage,
                   conn: Connection) -> tuple[CameraFeed, bool]:
        if msg.player is not None and msg.player != grant.slot:
            raise ProtocolError(ErrorCode.WRONG_PLAYER, f"the code is for player {grant.slot}",
                                msg.id, CloseCode.AUTH_FAILED)
        key = (grant.slot, msg.camera.id)
        feed = self.feeds.get(key)
        if feed is not None:
            token_ok = msg.resume_token is not None and secrets.compare_digest(
                msg.resume_token, feed.resume_token)
            if feed.conn is not None and not token_ok:
                raise ProtocolError(ErrorCode.SLOT_TAKEN, ref=msg.id,
                                    close_code=CloseCode.SLOT_TAKEN)
            if feed.conn is not None:
                old, feed.conn = feed.conn, None
                await old.close(CloseCode.REPLACED, ErrorMessage(
                    code=ErrorCode.REPLACED, message=message_for(ErrorCode.REPLACED), fatal=True))
            was_offline = not any(f.conn for f in self._slot_feeds(grant.slot))
            feed.conn = conn
            feed.disconnect_epoch += 1
            if was_offline:
                self.room.on_reconnect(grant.slot, self.now())
            self._after_room()
            return feed, True
        pipeline = await asyncio.get_running_loop().run_in_executor(
            self.hub.executor, self.hub.pipeline_factory, self.template, self.seed, msg.camera)
        stored = await self._stored_measures(grant.slot, pipeline)
        if key in self.feeds:  # another phone won the race while the pipeline was built
            raise ProtocolError(ErrorCode.SLOT_TAKEN, ref=msg.id, close_code=CloseCode.SLOT_TAKEN)
        recorder = None
        if self.hub.settings.record_dir is not None and grant.consent:
            recorder = StreamRecorder(self.hub.settings.record_dir, self.id, grant.slot, msg.camera)
        feed = CameraFeed(slot=grant.slot, camera=msg.camera, pipeline=pipeline,
                          resume_token=secrets.token_urlsafe(18), conn=conn,
                          primary=not self._slot_feeds(grant.slot), recorder=recorder,
                          stored_source=stored)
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
        self._wake.set()

    async def recalibrate(self, feed: CameraFeed) -> None:
        """Measure the player afresh. Tracking goes on meanwhile (lengths from the stream); the
        T-pose prompt is guidance: held, it replaces the estimate."""
        await asyncio.get_running_loop().run_in_executor(self.hub.executor,
                                                         feed.pipeline.recalibrate)
        feed.last_prompt = -1.0
        feed.calibration_saved = False
        if feed.conn is not None:
            feed.last_prompt = 0.0
            feed.conn.send(Calibration(prompt="t_pose", progress=0.0,
                                       message="Stand with both arms stretched out to the sides."))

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
            self.hub.settings.grace_s, lambda: asyncio.ensure_future(self._expire(feed, epoch)))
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
            await asyncio.get_running_loop().run_in_executor(self.hub.executor,
                                                             feed.pipeline.close)
        self._after_room()
        self._check_idle()

    # ---- estimation ------------------------------------------------------------------------
    def _estimate_batch(self, batch: list[tuple[CameraFeed, CaptureInput]]) -> list[Any]:
        """Runs on an estimation thread: detect (pictures), then push through the pipelines —
        in one round trip to the lane's worker process when they live in one. Errors are returned, not raised:
        a bad frame must never stop the session."""
        keypoints: list[np.ndarray | Exception] = []
        for feed, item in batch:
            if item.keypoints is not None:
                keypoints.append(item.keypoints)
                continue
            try:
                if feed.detector is None:
                    feed.detector = self.hub.detectors.for_stream()
                keypoints.append(choose_person(detect_people(feed.detector, item.jpeg or b"")))
            except PictureError as exc:
                keypoints.append(exc)
            except Exception as exc:
                log.exception("detection failed for session %s slot %s", self.id, feed.slot)
                keypoints.append(exc)
        todo = [i for i, kp in enumerate(keypoints) if not isinstance(kp, Exception)]
        out: list[Any] = list(keypoints)
        if todo and isinstance(batch[todo[0]][0].pipeline, RemotePipeline):
            try:
                events = EstimationPool.push_group([(batch[i][0].pipeline, keypoints[i],
                                                     batch[i][1].frame.t) for i in todo])
            except Exception as exc:
                events = [exc] * len(todo)
            for i, ev in zip(todo, events, strict=True):
                out[i] = ev
            return out
        for i in todo:
            feed, item = batch[i]
            try:
                out[i] = feed.pipeline.push(keypoints[i], item.frame.t)
            except Exception as exc:
                log.exception("estimation failed for session %s slot %s", self.id, feed.slot)
                out[i] = exc
        return out

    def _lane(self, feed: CameraFeed) -> int:
        """The estimator a feed's frames run on: its worker process, or the one estimation thread."""
        pipeline = feed.pipeline
        return id(pipeline.worker) if isinstance(pipeline, RemotePipeline) else 0

    async def _estimate_loop(self) -> None:
        """Hand each idle lane (a worker process, or the estimation thread) the newest pending
        input of its feeds. Lanes run independently: a frame never waits for another lane's batch."""
        busy: set[int] = set()
        while not self._closed:
            await self._wake.wait()
            self._wake.clear()
            lanes: dict[int, list[tuple[CameraFeed, CaptureInput]]] = {}
            for feed in list(self.feeds.values()):
                if feed.pending is not None and (lane := self._lane(feed)) not in busy:
                    lanes.setdefault(lane, []).append((feed, feed.pending))
                    feed.pending = None
            for lane, batch in lanes.items():
                busy.add(lane)
                task = asyncio.create_task(self._estimate_lane(lane, batch, busy))
                self._lane_tasks.add(task)
                task.add_done_callback(self._lane_tasks.discard)

    async def _estimate_lane(self, lane: int, batch: list[tuple[CameraFeed, CaptureInput]],
                             busy: set[int]) -> None:
        try:
            events = await asyncio.get_running_loop().run_in_executor(
                self.hub.executor, self._estimate_batch, batch)
            now = self.now()
            for (feed, item), ev in zip(batch, events, strict=True):
                self._deliver(feed, item, ev, now)
            self._after_room()
        except Exception:  # a failed batch loses its frames, never the session
            log.exception("estimation batch failed in session %s", self.id)
        finally:
            busy.discard(lane)
            self._wake.set()  # input that arrived meanwhile

    async def _stored_measures(self, slot: int, pipeline: Any) -> str | None:
        """Give a joining player's pipeline their stored body measures (the limb lengths start
        from the person's own proportions); returns the stored record's source. A database that
        cannot be read leaves the population's proportions: never a failed join."""
        try:
            record = await asyncio.to_thread(self.hub.with_db, load_calibration,
                                             self.players[slot].participant_id)
            measures = measures_from_record(record)
            if measures is not None:
                await asyncio.get_running_loop().run_in_executor(
                    self.hub.executor, pipeline.use_measures, measures)
                return str(record.get("source", "tpose"))
        except Exception:  # degrade to the proportions: the session goes on
            log.exception("stored body measures of slot %s not loaded", slot)
        return None

    async def _save_calibration(self, feed: CameraFeed, at_end: bool = False) -> None:
        """Store the body lengths a player's stream measured: a T-pose as soon as it completes;
        at the session's end the limbs measured from movement, unless a T-pose is stored."""
        measured = await asyncio.get_running_loop().run_in_executor(
            self.hub.executor, lambda: feed.pipeline.measured)
        if measured is None:
            return
        calibration, source = measured
        if at_end and source != "tpose" and feed.stored_source == "tpose":
            return
        await asyncio.to_thread(self.hub.with_db, save_calibration,
                                self.players[feed.slot].participant_id,
                                calibration_record(calibration, feed.camera, source))

    def _deliver(self, feed: CameraFeed, item: CaptureInput, ev: Any, now: float) -> None:
        conn = feed.conn
        if conn is not None:
            conn.send(Ack(ref=item.ref, camera=item.frame.camera, frame=item.frame.frame,
                          dropped=feed.dropped, dropped_total=feed.dropped_total))
        feed.dropped = []
        if isinstance(ev, Exception):
            if conn is not None:
                code = (ErrorCode.FRAME_UNREADABLE if isinstance(ev, PictureError)
                        else ErrorCode.ESTIMATION_FAILED)
                detail = f"{ev.code}: {ev}" if isinstance(ev, PictureError) else type(ev).__name__
                conn.send(ErrorMessage(code=code, message=message_for(code), detail=detail,
                                       ref=item.ref))
            return
        if conn is not None:
            self._prompt(feed, conn, ev)
            conn.send(_feedback(item, ev, self.results.get(feed.slot)))
        if feed.primary and (feed.slot, feed.camera.id) in self.feeds:
            self.room.on_pose(PoseInput(feed.slot, item.frame, ev), now)
            if getattr(ev, "body_source", "tpose") == "tpose" and ev.status == "tracking" \
                    and not feed.calibration_saved:
                feed.calibration_saved = True
                self.writer.put(f"the calibration of slot {feed.slot}",
                                lambda: self._save_calibration(feed))

    def _prompt(self, feed: CameraFeed, conn: Connection, ev: Any) -> None:
        progress = float(ev.calibration_progress)
        if ev.status == "calibrating" and (feed.last_prompt < 0 or
                                           progress - feed.last_prompt >= CALIBRATION_STEP):
            feed.last_prompt = progress
            conn.send(Calibration(prompt="t_pose", progress=min(max(progress, 0.0), 1.0),
                                  message="Stand with both arms stretched out to the sides."))
        elif ev.status == "tracking" and 0 <= feed.last_prompt < 1.0:
            feed.last_prompt = 1.0
            conn.send(Calibration(prompt="done", progress=1.0,
                                  message="Thank you! Calibration is done."))

    def _after_room(self) -> None:
        """Number the room's new events; hand its outcomes to the writer."""
        out = self.room.drain()
        for kind, slot, data in out.events:
            if kind == "exercise_result" and slot is not None and isinstance(data.get("quality"), float):
                done = self.results.get(slot, (0, 0.0))[0] + 1
                self.results[slot] = (done, round(100.0 * data["quality"], 1))
            self.event_seq += 1
            self.events.append(RoomEvent(seq=self.event_seq, kind=kind, player=slot, data=data))
        for outcome in out.outcomes:
            self.writer.put(f"a {type(outcome).__name__}",
                            lambda o=outcome: asyncio.to_thread(self.hub.with_db, results_db.record_result, o))

    # ---- displays --------------------------------------------------------------------------
    def subscribe(self, conn: Connection, last_seq: int | None) -> int:
        """Add a display; returns how many buffered events it will be sent again."""
        cursor = self.event_seq if last_seq is None else min(last_seq, self.event_seq)
        self.displays[conn] = cursor
        self._idle_epoch += 1
        return sum(1 for e in self.events if e.seq > cursor)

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
                events = [e for e in self.events if e.seq > cursor]
                rendered[cursor] = Snapshot(session=self.id, seq=self.snapshot_seq, t=now,
                                            game=self.game, players=players,
                                            game_state=game_state, events=events).model_dump_json()
            conn.send(rendered[cursor])
            self.displays[conn] = self.event_seq

    def _camera_links(self, slot: int) -> list[CameraLink]:
        return [CameraLink(id=f.camera.id, primary=f.primary, connected=f.conn is not None,
                           mode=f.mode)  # type: ignore[arg-type]
                for f in self._slot_feeds(slot)]

    async def _snapshot_loop(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.hub.settings.snapshot_hz
        tick = loop.time()
        while not self._closed:
            tick += period
            await asyncio.sleep(max(0.0, tick - loop.time()))
            if loop.time() - tick > period:  # fell behind (e.g. suspended): do not burst
                tick = loop.time()
            if self.displays:
                self._broadcast()
            else:
                self._game_state = self.room.state(self.now())[1]  # a game's clock runs unwatched too
            self._after_room()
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
            self.hub.settings.grace_s * 2,
            lambda: asyncio.ensure_future(self._dispose_if_idle(epoch)))

    async def _dispose_if_idle(self, epoch: int) -> None:
        if not self._closed and epoch == self._idle_epoch and not self.displays and not any(
                f.conn for f in self.feeds.values()):
            await self.close(ended=False)

    async def close(self, ended: bool, code: int = CloseCode.SESSION_ENDED,
                    error: ErrorCode = ErrorCode.SESSION_ENDED) -> None:
        """Score what is in progress, store it, tell the displays, close every socket."""
        if self._closed:
            return
        self._closed = True
        for task in self._lane_tasks:  # estimates still in flight are not delivered any more
            task.cancel()
        self.hub.live.pop(self.id, None)
        self.room.close(self.now())
        self._after_room()
        if ended:
            self.room_event("session_ended", **(
                {} if error == ErrorCode.SESSION_ENDED else {"reason": error.value}))
        for feed in self.feeds.values():
            if feed.primary and not feed.calibration_saved:
                self.writer.put(f"the body measures of slot {feed.slot}",
                                lambda f=feed: self._save_calibration(f, at_end=True))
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
        self._wake.set()
        await asyncio.to_thread(self.hub.with_db, results_db.write_summary, self.id,
                                len(self.joined), self.now())
        if ended:
            await asyncio.to_thread(self.hub.with_db, sessions_db.mark_ended, self.id)

    def room_event(self, kind: str, slot: int | None = None, **data: Any) -> None:
        self.event_seq += 1
        self.events.append(RoomEvent(seq=self.event_seq, kind=kind, player=slot,  # type: ignore[arg-type]
                                     data=data))


class JoinGuard:
    """Counts refused join codes per client address over the last minute."""

    def __init__(self, per_minute: int) -> None:
        self.per_minute = per_minute
        self._failures: dict[str, deque[float]] = {}
        self._checking: dict[str, int] = {}  # codes of an address being looked up right now

    def _recent(self, address: str) -> deque[float]:
        times = self._failures.pop(address, deque())
        now = time.monotonic()
        while times and now - times[0] > 60.0:
            times.popleft()
        if times:  # addresses without recent failures are forgotten
            self._failures[address] = times
        return times

    def reserve(self, address: str) -> bool:
        """Take a try before the code is looked up (checked and counted in one step, so parallel
        guesses cannot all pass the check): False when the address has none left. Every True
        is followed by `release` once the look-up is done (and `failed` if the code was wrong)."""
        if len(self._recent(address)) + self._checking.get(address, 0) >= self.per_minute:
            return False
        self._checking[address] = self._checking.get(address, 0) + 1
        return True

    def release(self, address: str) -> None:
        left = self._checking.pop(address, 0) - 1
        if left > 0:
            self._checking[address] = left

    def failed(self, address: str) -> None:
        times = self._recent(address)
        times.append(time.monotonic())
        self._failures[address] = times


RoomFactory = Callable[[LiveSession], Room]


def _exercise_room(live: LiveSession) -> Room:
    if live.template is None:
        raise ValueError("an exercise session needs a template")
    return ExerciseRoom(live.id, load_template(live.template))


GAMES: dict[str, RoomFactory] = {"exercise": _exercise_room, **ROOM_FACTORIES}


class SessionHub:
    """All live sessions of this server process."""

    def __init__(self, settings: Settings, sessions: sessionmaker[Session],
                 pipeline_factory: PipelineFactory, detectors: FrameDetectors | None = None,
                 games: dict[str, RoomFactory] | None = None) -> None:
        self.settings = settings
        self.sessions = sessions
        self.pipeline_factory = pipeline_factory
        self.detectors = detectors or FrameDetectors()
        self.games = games or GAMES
        self.live: dict[int, LiveSession] = {}
        self.join_guard = JoinGuard(settings.join_failures_per_minute)
        self.sockets = AddressCaps(settings)  # /ws/* sockets per client address
        # One estimation thread; with worker processes, one thread per worker talks to it.
        self.executor = ThreadPoolExecutor(max_workers=max(1, settings.estimation_processes),
                                           thread_name_prefix="estimation")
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
            players = {p.slot: PlayerInfo(p.slot, p.participant_id, p.participant.display_name)
                       for p in row.players}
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
                await live.close(ended=False, code=CloseCode.GOING_AWAY,
                                 error=ErrorCode.SERVER_SHUTDOWN)
        if self.pool is not None:
            await asyncio.to_thread(self.pool.close)
            self.pool = None
        self.executor.shutdown(wait=True, cancel_futures=True)

"""Two-player whack-a-mole (thesis §5.1.2): one picks the column, the other the row, together.

A 3 × 3 grid of holes. Moles pop up one at a time on the beat at random holes (seeded) and stay
up for `up_beats` beats. Player one (the lower slot) picks the column with their held pose —
left arm up, both arms up, right arm up: left, middle, right; player two picks the row — both
arms up, arms out to the side, arms forward: top, middle, bottom. A mole is hit when both hold
their choice at the same moment. The team's reaction time (pop to hit) and each player's (pop to
their pose) are scored; a mole that hides again costs nothing and stays up longer next time,
quick hits make the next ones a little quicker. The game waits while either player is paused. At
the end of each round the two players' rhythm-motion synchronisation is measured
(server.games.sync). Rules and events: docs/games.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from server.games.engine import GameConfigError, GameRoom, Seat
from server.games.pose_hold import HoldConfig
from server.games.rhythm import check_tempo
from server.games.sync import SyncResult, synchronisation
from server.protocol.game_state import WhackAMoleState

COLUMN_POSES = ("left_up", "arms_up", "right_up")
ROW_POSES = ("arms_up", "arms_side", "arms_forward")
GRID = 3
MOVE_S = 2.5  # each player's move is scored over this long from the pop (rest → into the pose)
HIT_POINTS, SPEED_POINTS = 100.0, 100.0


@dataclass(frozen=True)
class MoleSettings:
    tempo_bpm: float = 60.0
    moles: int = 8
    up_beats: float = 8.0
    min_up_beats: float = 5.0
    max_up_beats: float = 12.0
    gap_beats: float = 2.0
    pass_share: float = 0.5
    rounds: int = 3
    holes: tuple[tuple[int, int], ...] | None = None  # (row, column) per mole; None: seeded random

    def validate(self) -> MoleSettings:
        check_tempo(self.tempo_bpm)
        if not 1 <= self.moles <= 100:
            raise GameConfigError("game.error.moles", f"{self.moles} moles; allowed 1..100")
        if not 1 <= self.rounds <= 20:
            raise GameConfigError("game.error.rounds", f"{self.rounds} rounds; allowed 1..20")
        if not (1 <= self.min_up_beats <= self.up_beats <= self.max_up_beats and self.gap_beats >= 0):
            raise GameConfigError("game.error.timing", "1 <= min_up_beats <= up_beats <= max_up_beats")
        if self.holes is not None and (
            len(self.holes) < self.moles or any(not (0 <= r < GRID and 0 <= c < GRID) for r, c in self.holes)
        ):
            raise GameConfigError("game.error.holes", f"holes needs {self.moles} (row, column) in 0..2")
        return self


@dataclass
class Mole:
    index: int
    row: int
    col: int
    pop_beat: float
    popped_at: float
    result: str | None = None  # "hit" | "hid"
    resolved_at: float | None = None
    reaction_s: float | None = None
    got_it: tuple[float | None, float | None] = (None, None)  # when each player was in position


class WhackAMoleRoom(GameRoom):
    game = "whack_a_mole"
    state_model = WhackAMoleState
    min_players = max_players = 2
    waits_for_everyone = True

    def __init__(
        self, settings: MoleSettings | None = None, seed: int = 0, hold: HoldConfig | None = None, tick_hz: float = 30.0
    ):
        self.settings = (settings or MoleSettings()).validate()
        super().__init__(seed, hold, tick_hz)
        self.rounds = self.settings.rounds
        self.up_beats = self.settings.up_beats
        self.pair: tuple[Seat, Seat] | None = None
        self.moles: list[Mole] = []
        self.beat = 0.0
        self.next_pop = 0.0
        self.quick_hits = 0
        self.points = 0.0
        self._trajectories: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
        self.last_sync: SyncResult | None = None

    def _start_round(self, players: list[Seat], now: float) -> None:
        first, second = sorted(players, key=lambda s: s.slot)
        self.pair = (first, second)
        self.moles, self.beat, self.next_pop, self.quick_hits, self.points = [], 0.0, 1.0, 0, 0.0
        self._trajectories = ([], [])

    def aim(self) -> tuple[int | None, int | None]:
        """(row, column) the players point at; None for a player not holding a grid pose."""
        if self.pair is None:
            return None, None
        col_pose, row_pose = self.pair[0].hold.held, self.pair[1].hold.held
        return (
            ROW_POSES.index(row_pose) if row_pose in ROW_POSES else None,
            COLUMN_POSES.index(col_pose) if col_pose in COLUMN_POSES else None,
        )

    def _play_tick(self, dt: float, now: float) -> None:
        assert self.pair is not None
        s = self.settings
        for seat, trajectory in zip(self.pair, self._trajectories, strict=True):
            fresh = seat.last_seen is not None and now - seat.last_seen <= 2 * self.period
            trajectory.append(seat.angles if fresh and seat.angles is not None else np.full((2, 4), np.nan))
        self.beat += dt * self.tempo / 60.0
        mole = self.moles[-1] if self.moles and self.moles[-1].result is None else None
        if mole is None:
            if len(self.moles) < s.moles and self.beat >= self.next_pop:
                self._pop(now)
            return
        row, col = self.aim()
        wanted = (COLUMN_POSES[mole.col], ROW_POSES[mole.row])
        got = list(mole.got_it)
        for i, seat in enumerate(self.pair):
            if got[i] is None and seat.hold.held == wanted[i]:
                got[i] = max(seat.hold.since or now, mole.popped_at)
        mole.got_it = (got[0], got[1])
        if (row, col) == (mole.row, mole.col):
            self._resolve(mole, "hit", now)
        elif self.beat >= mole.pop_beat + self.up_beats:
            self._resolve(mole, "hid", now)

    @property
    def tempo(self) -> float:
        return self.settings.tempo_bpm

    def _pop(self, now: float) -> None:
        s, index = self.settings, len(self.moles)
        if s.holes is not None:
            row, col = s.holes[index]
        else:
            last = (self.moles[-1].row, self.moles[-1].col) if self.moles else None
            holes = [(r, c) for r in range(GRID) for c in range(GRID) if (r, c) != last]
            row, col = holes[int(self.rng.integers(len(holes)))]
        self.moles.append(Mole(index, row, col, self.beat, now))
        self.emit(
            "mole_up",
            None,
            index=index,
            row=row,
            col=col,
            up_s=self.up_beats * 60.0 / self.tempo,
            column_pose=COLUMN_POSES[col],
            row_pose=ROW_POSES[row],
            message="game.mole.up",
        )

    def _resolve(self, mole: Mole, result: str, now: float) -> None:
        assert self.pair is not None
        s = self.settings
        mole.result, mole.resolved_at = result, now
        up_s = self.up_beats * 60.0 / self.tempo
        if result == "hit":
            mole.reaction_s = now - mole.popped_at
            gained = HIT_POINTS + SPEED_POINTS * max(0.0, 1.0 - mole.reaction_s / up_s)
            self.points += gained
            for seat in self.pair:
                seat.points += gained / 2
            self.quick_hits = self.quick_hits + 1 if mole.reaction_s < up_s / 2 else 0
            if self.quick_hits >= 2:
                self.quick_hits = 0
                self._set_up_beats(max(s.min_up_beats, self.up_beats - 1.0))
            self.emit(
                "mole_hit", None, index=mole.index, reaction_s=mole.reaction_s, points=gained, message="game.mole.hit"
            )
        else:
            self.quick_hits = 0
            self._set_up_beats(min(s.max_up_beats, self.up_beats + 2.0))
            self.emit("mole_hid", None, index=mole.index, message="game.mole.hid")
        self.next_pop = self.beat + s.gap_beats
        wanted = (COLUMN_POSES[mole.col], ROW_POSES[mole.row])
        for seat, pose, got in zip(self.pair, wanted, mole.got_it, strict=True):
            reaction = None if got is None else got - mole.popped_at
            end = max(now, mole.popped_at + MOVE_S)
            self.schedule_exercise(seat, pose, mole.popped_at, end, MOVE_S, (mole.popped_at, now), reaction)

    def _set_up_beats(self, beats: float) -> None:
        if beats != self.up_beats:
            self.up_beats = beats
            self.emit(
                "difficulty_changed",
                None,
                up_s=beats * 60.0 / self.tempo,
                message="game.mole.longer" if beats > self.settings.up_beats else "game.mole.quicker",
            )

    def _round_over(self) -> bool:
        done = len(self.moles) == self.settings.moles and all(m.result for m in self.moles)
        return done or any(seat.left for seat in self.pair or ())

    def _round_results(self, now: float) -> dict[int, dict[str, Any]]:
        if self.pair is None:
            return {}
        a, b = (np.array(t) if t else np.empty((0, 2, 4)) for t in self._trajectories)
        self.last_sync = synchronisation(a, b, 1.0 / self.period, self.tempo)
        hits = [m for m in self.moles if m.result == "hit"]
        team = [m.reaction_s for m in hits if m.reaction_s is not None]
        self.emit(
            "sync_result", None, round=self.round, players=[s.slot for s in self.pair], **self.last_sync.as_dict()
        )
        out = {}
        for i, seat in enumerate(self.pair):
            own = [got - m.popped_at for m in self.moles if (got := m.got_it[i]) is not None]
            out[seat.slot] = {
                "cleared": len(hits) >= self.settings.pass_share * self.settings.moles,
                "hits": len(hits),
                "moles": self.settings.moles,
                "points": round(self.points, 1),
                "team_reaction_s": sum(team) / len(team) if team else None,
                "reaction_s": sum(own) / len(own) if own else None,
                "role": "column" if i == 0 else "row",
                "sync": self.last_sync.as_dict(),
            }
        return out

    def _game_state(self) -> dict[str, Any]:
        mole = self.moles[-1] if self.moles and self.moles[-1].result is None else None
        row, col = self.aim()
        return {
            "grid": GRID,
            "column_poses": list(COLUMN_POSES),
            "row_poses": list(ROW_POSES),
            "tempo_bpm": self.tempo,
            "up_s": self.up_beats * 60.0 / self.tempo,
            "roles": {} if self.pair is None else {"column": self.pair[0].slot, "row": self.pair[1].slot},
            "aim": {"row": row, "col": col},
            "mole": None if mole is None else {"index": mole.index, "row": mole.row, "col": mole.col},
            "hits": sum(m.result == "hit" for m in self.moles),
            "moles_done": sum(bool(m.result) for m in self.moles),
            "points": round(self.points, 1),
        }

"""What a boccia room shows: its `game_state` for the displays (docs/boccia.md, "Room snapshot"),
built from the room's court, end and match; the rules are in boccia.py and boccia_rules.py."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from server.games.boccia_rules import FACING, side_of

if TYPE_CHECKING:
    from server.games.boccia import BocciaRoom
    from server.games.boccia_rules import Side
    from server.games.engine import Seat


def ball_state(room: BocciaRoom, robot: str) -> dict[str, Any]:
    ball = room.balls.get(robot)
    end = room.end
    pos = ball.position if ball is not None and ball.position is not None else room.last_seen.get(robot)
    thrown = end is not None and (robot in end.order or (robot == "jack" and end.jack_thrown))
    state: dict[str, Any] = {
        "robot": robot,
        "position": None if pos is None else [round(pos[0], 3), round(pos[1], 3)],
        "tracked": bool(ball is not None and ball.position is not None and ball.seen),
        "on_court": bool(ball is not None and ball.on_court),
        "link": str(ball.link) if ball is not None and ball.link is not None else None,
        "thrown": thrown,
    }
    side = side_of(robot)
    if side is not None:
        dead = end is not None and robot in end.dead
        state.update(
            side=str(side),
            colour=str(side),
            dead=dead,
            distance_m=room.distance(robot, live=True) if thrown and not dead else None,
        )
    return state


def game_state(room: BocciaRoom) -> dict[str, Any]:
    g = room.court.geometry
    end = room.end
    closest = None
    if end is not None and end.order:
        d = [(room.distance(r, live=True), side_of(r)) for r in end.order]
        live = sorted((x, str(s)) for x, s in d if x is not None)
        if live:
            tie = len(live) > 1 and live[1][1] != live[0][1] and live[1][0] - live[0][0] <= end.rules.tie_m
            closest = {"side": "tie" if tie else live[0][1], "distance_m": live[0][0]}
    turn = None
    if room.turn is not None and room.stage in ("throw", "rolling"):
        turn = {
            "side": str(room.turn.side),
            "slot": room.turn.seat.slot,
            "participant": room.turn.seat.info.name,
            "jack": room.turn.jack,
            "robot": room.turn.robot,
        }
    winner = room.match.winner() if room.match.finished else None
    return {
        "court": {
            "view_m": list(g.view_m),
            "bounds_m": list(g.court_bounds),
            "ball_radius_m": g.ball_radius_m,
            "cross_m": list(room.cross),
            "facing_rad": FACING,
        },
        "camera": room.snap.camera if room.snap is not None else "ok",
        "court_status": room.court_status,
        "stage": room.stage,
        "end": end.number if end is not None else 0,
        "ends": room.settings.ends,
        "balls_per_side": room.settings.balls_per_side,
        "turn": turn,
        "jack": ball_state(room, "jack"),
        "balls": [ball_state(room, r) for r in room.names[1:]],
        "sides": {
            str(side): {
                "slots": [s.slot for s in seats],
                "participants": [s.info.name for s in seats],
                "balls_left": room.settings.balls_per_side - (end.rules.thrown[side] if end else 0),
            }
            for side, seats in _sides(room).items()
        },
        "closest": closest,
        "last_throw": room.last_throw,
        "ends_scored": [
            {
                "end": i + 1,
                "side": None if r.side is None else str(r.side),
                "points": {str(s): p for s, p in r.points.items()},
            }
            for i, r in enumerate(room.match.results)
        ],
        "totals": room.totals(),
        "winner": (str(winner) if winner else "draw") if room.match.finished else None,
        "paused_reason": room.paused_reason,
        "paused_robot": room.paused_robot,
    }


def _sides(room: BocciaRoom) -> dict[Side, list[Seat]]:
    """The match's sides; before it, the sides the players in the room would get, so that every
    screen shows a player in their side's colour from the lobby on (issue 18)."""
    if any(room.sides.values()):
        return room.sides
    return room.sides_for([s for s in room.seats.values() if not s.left])

extends Node
## What the display knows about the session, folded from the server's snapshots: the players,
## the game's state, each player's results so far, and which screen that calls for. Holds no game
## rules: the server decides, this only reads.

signal changed

const MAX_NAME := 24
const Ui := preload("res://scripts/ui.gd")
## Boccia players wear their side's colour on every screen (issue 18: red in the match, blue in the lobby).
const SIDE_COLOURS := {"red": Ui.VERMILLION, "blue": Ui.SKY_BLUE}

var game := ""
var join_codes: Array = []  # one per player slot, from the server's `subscribed`
var player_names: Array = []  # one per player slot, from `subscribed` (the lobby before they join)
var players := {}  # slot -> player state of the last snapshot (+ "cameras")
var game_state := {}
var results := {}  # slot -> {"repetitions", "quality_sum", "points"}
var ended := false
var unknown_player_events := 0
var t := 0.0
var _cameras := {}  # slot -> {camera id: true}


## A fresh start, for the next session on the same display.
func reset() -> void:
	game = ""
	join_codes = []
	player_names = []
	players = {}
	game_state = {}
	results = {}
	ended = false
	t = 0.0
	_cameras = {}
	changed.emit()


func apply_subscribed(message: Dictionary) -> void:
	join_codes = _list(message.get("join_codes"))
	player_names = _list(message.get("player_names")).map(func(n): return short_name(str(n)))
	changed.emit()  # the lobby names and codes its players before any of them joins


func apply_snapshot(message: Dictionary) -> void:
	game = str(message.get("game", game))
	t = _number(message.get("t"), t)
	var new_players := {}
	for raw in _list(message.get("players")):
		if raw is Dictionary and raw.get("slot") is float:
			var slot := int(raw["slot"])
			var player: Dictionary = raw.duplicate()
			player["participant"] = short_name(str(raw.get("participant", "")))
			var frame = raw.get("last_frame")
			if frame is Dictionary and frame.get("camera") is String:
				_cameras.get_or_add(slot, {})[frame["camera"]] = true
			player["cameras"] = _cameras.get(slot, {}).keys()
			new_players[slot] = player
	players = new_players
	game_state = message.get("game_state") if message.get("game_state") is Dictionary else {}
	for event in _list(message.get("events")):
		if event is Dictionary:
			_apply_event(event)
	for event in _list(game_state.get("events")):
		if event is Dictionary and event.get("kind") == "round_result":
			_apply_round_result(event)
	changed.emit()


func _apply_event(event: Dictionary) -> void:
	var kind = event.get("kind")
	if kind == "session_ended":
		ended = true
		return
	if not event.get("player") is float:
		return
	var slot := int(event["player"])
	if not players.has(slot):
		unknown_player_events += 1
		return
	if kind == "exercise_result":
		var data: Dictionary = event.get("data") if event.get("data") is Dictionary else {}
		var entry: Dictionary = results.get_or_add(slot, {"repetitions": 0, "quality_sum": 0.0, "points": 0.0})
		entry["repetitions"] += 1
		# quality: the movement match / 100 of the repetition or game move (docs/templates.md)
		entry["quality_sum"] += clampf(_number(data.get("quality"), 0.0), 0.0, 1.0)


func _apply_round_result(event: Dictionary) -> void:
	# Game rooms carry round results in game_state.events (docs/games.md); numbered by game_seq.
	var slot = event.get("player")
	if slot is float and players.has(int(slot)) and event.get("data") is Dictionary:
		var entry: Dictionary = results.get_or_add(int(slot), {"repetitions": 0, "quality_sum": 0.0, "points": 0.0})
		entry["points"] = maxf(entry["points"], _number(event["data"].get("points"), 0.0))


## The screen the session calls for: lobby, calibration, countdown, rhythm, whack_a_mole,
## exercise or results.
func screen() -> String:
	if ended:
		return "results"
	var phase = game_state.get("phase")
	if phase is String:
		match phase:
			"lobby", "calibration", "countdown":
				return phase
			"play":
				return game if game in ["rhythm", "whack_a_mole"] else "exercise"
			"results", "finished":
				return "results"
	var active := players.values().filter(func(p): return p.get("connected") and p.get("status") != "waiting")
	if active.is_empty():
		return "lobby"
	if active.any(func(p): return p.get("status") == "calibrating"):
		return "calibration"
	return "exercise"


func colour_of(slot: int) -> Color:
	var sides = game_state.get("sides")
	if sides is Dictionary:
		for side in sides:
			if (
				SIDE_COLOURS.has(side)
				and sides[side] is Dictionary
				and _list(sides[side].get("slots")).has(float(slot))
			):
				return SIDE_COLOURS[side]
	return Ui.player_colour(slot)


func player_name(slot: int) -> String:
	return players[slot]["participant"] if players.has(slot) else tr("PLAYER_UNKNOWN")


func score_of(slot: int) -> float:
	var player: Dictionary = players.get(slot, {})
	return maxf(_number(player.get("score"), 0.0), results.get(slot, {}).get("points", 0.0))


func quality_of(slot: int) -> float:
	var entry: Dictionary = results.get(slot, {})
	if entry.get("repetitions", 0) == 0:
		return -1.0
	return entry["quality_sum"] / entry["repetitions"]


static func short_name(name: String) -> String:
	name = name.strip_edges()
	return name if name.length() <= MAX_NAME else name.left(MAX_NAME - 1) + "…"


static func _number(value, default: float) -> float:
	return value if value is float and is_finite(value) else default


static func _list(value) -> Array:
	return value if value is Array else []

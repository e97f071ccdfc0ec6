extends Node
## Test entry point (docs/display.md, "How the tests work"), on when the display is started with
## `--record=FILE` and/or `--shots=DIR`. Records every screen and connection state the display
## went through and the players and scores it showed; writes FILE and quits with status 0 once
## `--exit-on=SCREEN` has been shown for a moment, or 1 after `--timeout=S` seconds. With
## `--shots=DIR` it saves DIR/display-<screen>.png of each screen (needs a real renderer).

const SETTLE_S := 1.5
const SHOT_AFTER_S := 0.6

var record := {"screens": [], "connection": [], "players": {}, "results": {}, "ignored": [], "beats": 0, "replayed": []}
var _settings: Dictionary
var _main: Control
var _shot_pending := {}


func _ready() -> void:
	_main = get_parent()
	_settings = _main.settings
	_main.screen_changed.connect(_on_screen)
	_main.connection.state_changed.connect(_on_connection)
	_main.connection.ignored.connect(func(reason): record["ignored"].append(reason))
	_main.connection.subscribed.connect(func(message): record["replayed"].append(message.get("replayed")))
	_main.session.changed.connect(_on_session, CONNECT_DEFERRED)  # after the screen has redrawn
	get_tree().node_added.connect(_on_node_added)
	get_tree().create_timer(float(_settings.get("timeout", 120))).timeout.connect(_finish.bind(1))
	record["locale"] = TranslationServer.get_locale()
	record["font"] = _main.font_path


func _on_node_added(node: Node) -> void:
	if node.has_signal("beat"):  # the games' beat (beat.gd): count the clicks it played
		node.beat.connect(func(_number): record["beats"] += 1)


func _on_screen(screen: String) -> void:
	record["screens"].append(screen)
	_save()
	if _settings.has("shots"):
		_shoot_later(screen)
	if screen == _settings.get("exit-on", ""):
		get_tree().create_timer(SETTLE_S).timeout.connect(_finish.bind(0))


func _on_connection(state: String) -> void:
	record["connection"].append(state)
	_save()
	if _settings.has("shots") and state == "reconnecting":
		_shoot_later("reconnecting")


func _on_session() -> void:
	var session: Node = _main.session
	for slot in session.players:
		record["players"][str(slot)] = session.players[slot]["participant"]
		record["results"][str(slot)] = {
			"exercises_done": int(session.players[slot].get("exercises_done", 0)),
			"score": session.score_of(slot),
			"quality": session.quality_of(slot),
		}
	record["unknown_player_events"] = session.unknown_player_events
	var current = _main.get_child(0)  # the screen (main.gd keeps it first)
	if current.get("shown") is Dictionary:  # a screen that says what it shows (boccia.gd): every value seen
		for key in current.shown:
			var seen: Array = record.get_or_add("shown", {}).get_or_add(key, [])
			if not current.shown[key] in seen:
				seen.append(current.shown[key])
				_save()  # a test may wait for what a screen says, not only for the screen


func _shoot_later(shot: String) -> void:
	if _shot_pending.has(shot):
		return
	_shot_pending[shot] = true
	await get_tree().create_timer(_shot_delay(shot)).timeout
	if shot != record["screens"][-1] and shot != "reconnecting":
		_shot_pending.erase(shot)  # the screen went by too fast: take it next time it shows
		return
	var image := get_viewport().get_texture().get_image()
	image.save_png(str(_settings["shots"]).path_join("display-%s.png" % shot))


## `--shot-delay=rhythm:4,whack_a_mole:4`: wait longer before the shot of these screens.
func _shot_delay(shot: String) -> float:
	for item in str(_settings.get("shot-delay", "")).split(",", false):
		if item.get_slice(":", 0) == shot:
			return float(item.get_slice(":", 1))
	return SHOT_AFTER_S


func _finish(status: int) -> void:
	record["status"] = status
	_save()
	get_tree().quit(status)


## Written at every screen and connection change and each new thing a screen says too, so a test
## can wait for them.
func _save() -> void:
	if _main.pairing != null:
		record["pairing_code"] = _main.pairing.code
		record["paired_session"] = _main.pairing.session_id
	if _settings.has("record"):
		var file := FileAccess.open(str(_settings["record"]), FileAccess.WRITE)
		file.store_string(JSON.stringify(record, "  "))
		file.close()

extends Control
## The rhythm game (docs/games.md): one track per player, five lanes (one per pose), gates falling
## towards the player's ball, each open in one lane. Drawn from game_state.tracks as it comes.

const Ui := preload("res://scripts/ui.gd")
const Beat := preload("res://scripts/beat.gd")
const PlayerCard := preload("res://scenes/player_card.tscn")

var session: Node
var options := {}
var _beat: Node
var _canvases := {}  # slot -> Control
var _cards := {}  # slot -> player_card.gd: the name and points above the track
@onready var _tracks: HBoxContainer = $Page/Tracks
@onready var _info: Label = $Page/Info


func _ready() -> void:
	_beat = Beat.new()
	add_child(_beat)
	session.changed.connect(_refresh)
	_refresh()


func _process(_delta: float) -> void:
	for canvas in _canvases.values():
		canvas.queue_redraw()


func _tracks_state() -> Dictionary:
	var tracks = session.game_state.get("tracks")
	return tracks if tracks is Dictionary else {}


func _refresh() -> void:
	var tracks := _tracks_state()
	var tempo = session.game_state.get("tempo_bpm")
	var round_text := ""
	if session.game_state.get("round") is float:
		round_text = tr("ROUND_OF") % [int(session.game_state["round"]), int(session.game_state.get("rounds", 1))]
	_info.text = "%s   %s" % [round_text, tr("TEMPO") % roundi(tempo) if tempo is float else ""]
	for key in tracks.keys().slice(0, 4):
		var slot := int(key) if str(key).is_valid_int() else -1
		if slot < 0 or not session.players.has(slot):
			continue  # a track for a player the snapshot does not list: nothing to draw
		if not _canvases.has(slot):
			var canvas := Control.new()
			canvas.size_flags_horizontal = Control.SIZE_EXPAND_FILL
			canvas.size_flags_vertical = Control.SIZE_EXPAND_FILL
			canvas.draw.connect(_draw_track.bind(canvas, slot))
			_tracks.add_child(canvas)
			_canvases[slot] = canvas
			_cards[slot] = _card(canvas)
		var points := float(tracks[key].get("points", 0)) if tracks[key] is Dictionary else 0.0
		var title := "%s   %s" % [session.player_name(slot), Ui.points_text(roundi(points))]
		_cards[slot].show_player(session.players[slot], title, Ui.player_colour(slot))
		if tracks[key] is Dictionary and tracks[key].get("beat") is float and slot == _canvases.keys().min():
			_beat.update(tracks[key]["beat"])


func _draw_track(canvas: Control, slot: int) -> void:
	var track = _tracks_state().get(str(slot))
	if not track is Dictionary:
		return
	var lanes: Array = session.game_state.get("lanes", []) if session.game_state.get("lanes") is Array else []
	if lanes.is_empty():
		return
	var font := get_theme_default_font()
	var area := Rect2(Vector2(0, 150), canvas.size - Vector2(0, 260))
	var lane_w := area.size.x / lanes.size()
	canvas.draw_rect(area, Ui.PANEL)
	for i in lanes.size():
		var x := area.position.x + i * lane_w
		canvas.draw_line(Vector2(x, area.position.y), Vector2(x, area.end.y), Ui.BACKGROUND, 4)
		canvas.draw_multiline_string(
			font, Vector2(x, 94), Ui.pose_text(lanes[i]), HORIZONTAL_ALIGNMENT_CENTER, lane_w, 30, 2, Ui.MUTED
		)
	for gate in track.get("gates", []) if track.get("gates") is Array else []:
		if not (gate is Dictionary and gate.get("y") is float and gate.get("lane") is float):
			continue
		var y := area.position.y + clampf(gate["y"], 0.0, 1.0) * area.size.y
		var open_lane := int(gate["lane"])
		var bar := Ui.MUTED if gate.get("result") == "missed" else Ui.SKY_BLUE
		for i in lanes.size():
			var rect := Rect2(area.position.x + i * lane_w + 6, y - 14, lane_w - 12, 28)
			if i == open_lane:
				var edge := Ui.GREEN if gate.get("result") == "passed" else Ui.YELLOW
				canvas.draw_rect(rect, edge, false, 6)
			else:
				canvas.draw_rect(rect, bar)
	var pulse: float = _beat.pulse
	var ball_y := area.end.y - 40
	var lane = track.get("lane")
	var ball_x := area.position.x + (int(lane) + 0.5) * lane_w if lane is float else area.get_center().x
	if not lane is float:
		ball_y = area.end.y + 60
	canvas.draw_circle(Vector2(ball_x, ball_y), 34 + 10 * pulse, Color(Ui.VERMILLION, 0.25 + 0.25 * pulse))
	canvas.draw_circle(Vector2(ball_x, ball_y), 30, Ui.VERMILLION)


## The track's head: a player card with the name only, flat, across the top of the track.
func _card(canvas: Control) -> Node:
	var card := PlayerCard.instantiate()
	canvas.add_child(card)
	card.use([], Vector2.ZERO)
	card.add_theme_stylebox_override("panel", StyleBoxEmpty.new())
	card.set_anchors_and_offsets_preset(Control.PRESET_TOP_WIDE)
	return card

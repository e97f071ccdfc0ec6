extends Control
## The rhythm game (docs/games.md): one track per player, five lanes (one per pose), gates falling
## towards the player's ball, each open in one lane. Drawn from game_state.tracks as it comes.
## Every lane and every gate's open lane shows a pictogram of its pose (pose_pictogram.gd).

const Ui := preload("res://scripts/ui.gd")
const Beat := preload("res://scripts/beat.gd")
const PlayerCard := preload("res://scenes/player_card.tscn")
const PosePictogram := preload("res://scripts/pose_pictogram.gd")
const PICTOGRAM := 96  # px: a lane's pose figure
const GATE_PICTOGRAM := 60  # px: the figure in a gate's open lane

var session: Node
var options := {}
var shown := {}  # the pictograms drawn (the test probe records it)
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
	var area := Rect2(Vector2(0, 262), canvas.size - Vector2(0, 372))
	var lane_w := area.size.x / lanes.size()
	canvas.draw_rect(area, Ui.PANEL)
	var figures := []
	for i in lanes.size():
		var x := area.position.x + i * lane_w
		canvas.draw_line(Vector2(x, area.position.y), Vector2(x, area.end.y), Ui.BACKGROUND, 4)
		var view := PosePictogram.draw(canvas, Vector2(x + lane_w / 2, 136), PICTOGRAM, lanes[i], Ui.TEXT)
		figures.append("%s:%s" % [lanes[i], view])
		canvas.draw_multiline_string(
			font, Vector2(x, 214), Ui.pose_text(lanes[i]), HORIZONTAL_ALIGNMENT_CENTER, lane_w, 30, 2, Ui.MUTED
		)
	shown["lanes_%d" % slot] = ",".join(figures)
	var gate_figures := []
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
				var box := rect.grow_individual(0, 22, 0, 22)
				canvas.draw_rect(box, Ui.BACKGROUND)
				canvas.draw_rect(box, edge, false, 6)
				var pose = gate.get("pose", lanes[i])
				var view := PosePictogram.draw(canvas, box.get_center(), GATE_PICTOGRAM, pose, Ui.TEXT)
				gate_figures.append("%d:%s:%s" % [int(gate.get("index", -1)), pose, view])
			else:
				canvas.draw_rect(rect, bar)
	shown["gates_%d" % slot] = ",".join(gate_figures)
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

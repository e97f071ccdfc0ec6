extends Control
## The plain exercise room: every player follows the session's template; a coach figure performs
## it (the template's angles through the same arm model), beside each player's skeleton, the pose
## the server sees and the repetitions done so far.

const Ui := preload("res://scripts/ui.gd")
const Skeleton := preload("res://scripts/skeleton.gd")

var session: Node
var options := {}
var shown := {}  # what the screen says now (the test probe records it)
var _cards := {}
var _row: HBoxContainer
var _coach: Node
var _coach_title: Label
var _coach_figure: Control
var _clock := 0.0


func _ready() -> void:
	var page := Ui.column(36)
	add_child(Ui.full(page))
	page.add_child(Ui.label(tr("EXERCISE_TITLE"), Ui.LARGE))
	_row = Ui.row(40)
	_row.size_flags_vertical = Control.SIZE_EXPAND_FILL
	page.add_child(_row)
	_add_coach()
	session.changed.connect(_refresh)
	_refresh()


func _add_coach() -> void:
	var template := str(session.game_state.get("template", ""))
	var main = get_parent()
	if template == "" or main == null or not main.get("settings") is Dictionary:
		return
	var panel := Ui.panel(Ui.BACKGROUND.lightened(0.12))
	panel.custom_minimum_size = Vector2(480, 0)
	_row.add_child(panel)
	var box := Ui.column(16)
	panel.add_child(box)
	box.add_child(Ui.label(tr("COACH_TITLE"), Ui.MEDIUM, Ui.TEXT))
	_coach_figure = Skeleton.new()
	_coach_figure.custom_minimum_size = Vector2(380, 420)
	box.add_child(_coach_figure)
	_coach_title = Ui.label("", Ui.MEDIUM, Ui.YELLOW)
	_coach_title.custom_minimum_size = Vector2(380, 0)
	box.add_child(_coach_title)
	_coach = preload("res://scripts/coach.gd").new()
	add_child(_coach)
	_coach.loaded.connect(_on_coach_loaded)
	_coach.fetch(str(main.settings.get("server", "")), template, str(main.settings.get("ca", "")))


func _on_coach_loaded() -> void:
	_coach_title.text = _coach.title
	shown["coach"] = _coach.title
	shown["coach_frames"] = _coach.frames.size()


func _process(delta: float) -> void:
	if _coach != null and not _coach.frames.is_empty():
		_clock += delta
		_coach_figure.show_angles(_coach.angles_at(_clock), Ui.TEXT)


func _refresh() -> void:
	var slots: Array = session.players.keys()
	slots.sort()
	for slot in slots.slice(0, 6):
		var player: Dictionary = session.players[slot]
		if not _cards.has(slot):
			_cards[slot] = _card(slot)
		var card: Dictionary = _cards[slot]
		card["name"].text = player["participant"]
		card["skeleton"].show_player(player, Ui.player_colour(slot))
		card["pose"].text = Ui.pose_text(player.get("pose"))
		var done := int(player.get("exercises_done", 0))
		card["count"].text = tr("EXERCISE_DONE") % done
		if done > 0 and player.get("score") is float:  # the exercise room's score: the last movement match
			card["count"].text += "\n" + tr("EXERCISE_MATCH") % roundi(player["score"])
		match player.get("status"):
			"no_person":
				card["status"].text = tr("STATUS_NOT_SEEN")
			"left":
				card["status"].text = tr("STATUS_LEFT")
			_:
				card["status"].text = "" if player.get("connected") else tr("STATUS_AWAY")


func _card(slot: int) -> Dictionary:
	var panel := Ui.panel()
	panel.custom_minimum_size = Vector2(480, 0)
	_row.add_child(panel)
	var box := Ui.column(16)
	panel.add_child(box)
	var result := {}
	result["name"] = Ui.label("", Ui.MEDIUM, Ui.player_colour(slot))
	result["name"].custom_minimum_size = Vector2(380, 0)
	box.add_child(result["name"])
	result["skeleton"] = Skeleton.new()
	result["skeleton"].custom_minimum_size = Vector2(380, 420)
	box.add_child(result["skeleton"])
	for key in ["pose", "count", "status"]:
		result[key] = Ui.label("", Ui.MEDIUM if key != "status" else Ui.SMALL)
		box.add_child(result[key])
	return result

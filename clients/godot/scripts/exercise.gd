extends Control
## The plain exercise room: every player follows the session's template; their skeleton, the
## pose the server sees and the repetitions done so far.

const Ui := preload("res://scripts/ui.gd")
const Skeleton := preload("res://scripts/skeleton.gd")

var session: Node
var options := {}
var _cards := {}
var _row: HBoxContainer


func _ready() -> void:
	var page := Ui.column(36)
	add_child(Ui.full(page))
	page.add_child(Ui.label(tr("EXERCISE_TITLE"), Ui.LARGE))
	_row = Ui.row(40)
	_row.size_flags_vertical = Control.SIZE_EXPAND_FILL
	page.add_child(_row)
	session.changed.connect(_refresh)
	_refresh()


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

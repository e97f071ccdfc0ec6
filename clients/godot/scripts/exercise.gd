extends Control
## The plain exercise room: every player follows the session's template; a coach figure performs
## it (the template's angles through the same arm model), beside each player's skeleton, the pose
## the server sees and the repetitions done so far. Layout: scenes/exercise.tscn.

const Ui := preload("res://scripts/ui.gd")
const PlayerCard := preload("res://scenes/player_card.tscn")

var session: Node
var options := {}
var shown := {}  # what the screen says now (the test probe records it)
var _cards := {}  # slot -> player_card.gd
var _coach: Node
var _clock := 0.0
@onready var _row: HBoxContainer = $Page/Row
@onready var _coach_title: Label = $Page/Row/Coach/Box/Name
@onready var _coach_figure: Control = $Page/Row/Coach/Box/Figure


func _ready() -> void:
	_add_coach()
	session.changed.connect(_refresh)
	_refresh()


func _add_coach() -> void:
	var template := str(session.game_state.get("template", ""))
	var main = get_parent()
	if template == "" or main == null or not main.get("settings") is Dictionary:
		return
	$Page/Row/Coach.visible = true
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
			_cards[slot] = _card()
		var card: Node = _cards[slot]
		card.show_player(player, player["participant"], session.colour_of(slot))
		card.pose.text = Ui.pose_text(player.get("pose"))
		var done := int(player.get("exercises_done", 0))
		card.count.text = tr("EXERCISE_DONE") % done
		if done > 0 and player.get("score") is float:  # the exercise room's score: the last movement match
			card.count.text += "\n" + tr("EXERCISE_MATCH") % roundi(player["score"])
		match player.get("status"):
			"no_person":
				card.status.text = tr("STATUS_NOT_SEEN")
			"left":
				card.status.text = tr("STATUS_LEFT")
			_:
				card.status.text = "" if player.get("connected") else tr("STATUS_AWAY")


func _card() -> Node:
	var card := PlayerCard.instantiate()
	card.custom_minimum_size = Vector2(480, 0)
	_row.add_child(card)
	card.use(["Skeleton", "Pose", "Count", "Status"], Vector2(380, 420))
	return card

extends Control
## Calibration: a T-pose prompt for each player, with their progress. Layout: scenes/calibration.tscn.

const PlayerCard := preload("res://scenes/player_card.tscn")
const Skeleton := preload("res://scripts/skeleton.gd")

var session: Node
var options := {}
var _cards := {}  # slot -> player_card.gd
@onready var _row: HBoxContainer = $Page/Row


func _ready() -> void:
	session.changed.connect(_refresh)
	_refresh()


func _refresh() -> void:
	var slots: Array = session.players.keys()
	slots.sort()
	for slot in slots.slice(0, 6):
		var player: Dictionary = session.players[slot]
		if not _cards.has(slot):
			_cards[slot] = _card()
		var card: Node = _cards[slot]
		var progress := clampf(float(player.get("calibration_progress", 0.0)), 0.0, 1.0)
		card.show_player(player, player["participant"], session.colour_of(slot))
		card.progress.value = progress * 100
		if progress >= 1.0:
			card.status.text = tr("CALIBRATION_DONE")
		elif player.get("status") == "no_person":
			card.status.text = tr("STATUS_NOT_SEEN")
		else:
			card.status.text = tr("CALIBRATION_PROGRESS") % roundi(progress * 100)


func _card() -> Node:
	var card := PlayerCard.instantiate()
	_row.add_child(card)
	card.use(["Skeleton", "Progress", "Status"], Vector2(360, 360))
	card.skeleton.guide = Skeleton.T_POSE
	return card

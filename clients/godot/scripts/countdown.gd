extends Control
## Countdown before a round: "3, 2, 1", large and slow.

const Ui := preload("res://scripts/ui.gd")

var session: Node
var options := {}
var _number: Label
var _round: Label


func _ready() -> void:
	var page := Ui.column(40)
	add_child(Ui.full(page))
	_round = Ui.label("", Ui.LARGE, Ui.MUTED)
	page.add_child(_round)
	_number = Ui.label("", 360, Ui.YELLOW)
	page.add_child(_number)
	page.add_child(Ui.label(tr("COUNTDOWN_GET_READY"), Ui.LARGE))
	session.changed.connect(_refresh)
	_refresh()


func _refresh() -> void:
	var state: Dictionary = session.game_state
	var left = state.get("countdown")
	_number.text = str(ceili(left)) if left is float and left > 0 else ""
	if state.get("round") is float and state.get("rounds") is float:
		# `round` counts the rounds started: the one counted down to is the next.
		_round.text = tr("ROUND_OF") % [int(state["round"]) + 1, int(state["rounds"])]

extends Control
## Countdown before a round: "3, 2, 1", large and slow. Layout: scenes/countdown.tscn.

var session: Node
var options := {}
@onready var _number: Label = $Page/Number
@onready var _round: Label = $Page/Round


func _ready() -> void:
	session.changed.connect(_refresh)
	_refresh()


func _refresh() -> void:
	var state: Dictionary = session.game_state
	var left = state.get("countdown")
	_number.text = str(ceili(left)) if left is float and left > 0 else ""
	if state.get("round") is float and state.get("rounds") is float:
		# `round` counts the rounds started: the one counted down to is the next.
		_round.text = tr("ROUND_OF") % [int(state["round"]) + 1, int(state["rounds"])]

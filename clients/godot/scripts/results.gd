extends Control
## Results: each player's score, the quality of their exercise, and a word of encouragement.
## Never a ranking of who did worst: every line is praise. Layout: scenes/results.tscn.

const Ui := preload("res://scripts/ui.gd")

var session: Node
var options := {}
var shown := {}  # what the screen says, for the tests (probe.gd)
@onready var _rows: VBoxContainer = $Page/Rows
@onready var _winner: Label = $Page/Winner


func _ready() -> void:
	session.changed.connect(_refresh)
	_refresh()


func _refresh() -> void:
	for child in _rows.get_children():
		child.queue_free()
	var slots: Array = session.players.keys()
	slots.sort()
	_winner.text = _boccia_winner()
	_winner.visible = _winner.text != ""
	shown["winner"] = _winner.text
	var games := ["rhythm", "whack_a_mole", "boccia"]
	for slot in slots.slice(0, 6):
		var line := Ui.row(32)
		var panel := Ui.panel()
		panel.add_child(line)
		_rows.add_child(panel)
		var title := Ui.label(session.player_name(slot), Ui.LARGE, session.colour_of(slot))
		shown["colour_%d" % slot] = session.colour_of(slot).to_html(false)
		title.custom_minimum_size = Vector2(480, 0)
		line.add_child(title)
		var score: String
		if session.game in games:
			score = Ui.points_text(roundi(session.score_of(slot)))
		else:
			score = tr("RESULTS_REPETITIONS") % int(session.players[slot].get("exercises_done", 0))
		var score_label := Ui.label(score, Ui.LARGE, Ui.YELLOW)
		score_label.custom_minimum_size = Vector2(380, 0)
		line.add_child(score_label)
		var quality: float = session.quality_of(slot)
		var text := tr("RESULTS_QUALITY") % roundi(quality * 100) if quality >= 0 else ""
		var quality_label := Ui.label(text, Ui.MEDIUM)
		quality_label.custom_minimum_size = Vector2(400, 0)
		line.add_child(quality_label)
		var praise := Ui.label(tr(_praise(quality)), Ui.MEDIUM, Ui.GREEN)
		praise.custom_minimum_size = Vector2(360, 0)
		line.add_child(praise)


## Boccia's match outcome: the room reaches results as its last end is scored.
func _boccia_winner() -> String:
	if session.game != "boccia":
		return ""
	var winner = session.game_state.get("winner")
	if winner in ["red", "blue"]:
		return tr("BOCCIA_WINNER") % tr("BOCCIA_SIDE_" + str(winner).to_upper())
	return tr("BOCCIA_DRAW") if winner == "draw" else ""


static func _praise(quality: float) -> String:
	if quality >= 0.75:
		return "PRAISE_EXCELLENT"
	if quality >= 0.4:
		return "PRAISE_GOOD"
	return "PRAISE_KEEP_GOING"

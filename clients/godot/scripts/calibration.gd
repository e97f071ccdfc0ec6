extends Control
## Calibration: a T-pose prompt for each player, with their progress.

const Ui := preload("res://scripts/ui.gd")
const Skeleton := preload("res://scripts/skeleton.gd")

var session: Node
var options := {}
var _cards := {}
var _row: HBoxContainer


func _ready() -> void:
	var page := Ui.column(36)
	add_child(Ui.full(page))
	page.add_child(Ui.label(tr("CALIBRATION_TITLE"), Ui.LARGE))
	page.add_child(Ui.label(tr("CALIBRATION_HOW"), Ui.MEDIUM, Ui.MUTED))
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
		var progress := clampf(float(player.get("calibration_progress", 0.0)), 0.0, 1.0)
		card["name"].text = player["participant"]
		card["bar"].value = progress * 100
		card["name"].add_theme_color_override("font_color", session.colour_of(slot))
		card["skeleton"].show_player(player, session.colour_of(slot))
		if progress >= 1.0:
			card["status"].text = tr("CALIBRATION_DONE")
		elif player.get("status") == "no_person":
			card["status"].text = tr("STATUS_NOT_SEEN")
		else:
			card["status"].text = tr("CALIBRATION_PROGRESS") % roundi(progress * 100)


func _card(slot: int) -> Dictionary:
	var panel := Ui.panel()
	panel.custom_minimum_size = Vector2(440, 0)
	_row.add_child(panel)
	var box := Ui.column(20)
	panel.add_child(box)
	var title := Ui.label("", Ui.MEDIUM, Ui.player_colour(slot))
	title.custom_minimum_size = Vector2(380, 0)
	box.add_child(title)
	var skeleton := Skeleton.new()
	skeleton.guide = Skeleton.T_POSE
	skeleton.custom_minimum_size = Vector2(360, 360)
	box.add_child(skeleton)
	var bar := ProgressBar.new()
	bar.custom_minimum_size = Vector2(360, 56)
	bar.show_percentage = false
	var fill := StyleBoxFlat.new()
	fill.bg_color = Ui.player_colour(slot)
	fill.set_corner_radius_all(16)
	var back := StyleBoxFlat.new()
	back.bg_color = Ui.BACKGROUND
	back.set_corner_radius_all(16)
	bar.add_theme_stylebox_override("fill", fill)
	bar.add_theme_stylebox_override("background", back)
	box.add_child(bar)
	var status := Ui.label("", Ui.SMALL)
	box.add_child(status)
	return {"name": title, "bar": bar, "status": status, "skeleton": skeleton}

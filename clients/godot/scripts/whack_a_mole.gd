extends Control
## Whack-a-mole for two (docs/games.md): a 3 × 3 grid; player one's pose picks the column, player
## two's the row; the mole is hit when both aim at it together. Drawn from game_state; layout:
## scenes/whack_a_mole.tscn.

const Ui := preload("res://scripts/ui.gd")
const Beat := preload("res://scripts/beat.gd")

var session: Node
var options := {}
var _beat: Node
@onready var _grid: Control = $Page/Grid
@onready var _info: Label = $Page/Info
@onready var _roles: Label = $Page/Roles


func _ready() -> void:
	_grid.draw.connect(_draw_grid)
	_beat = Beat.new()
	add_child(_beat)
	session.changed.connect(_refresh)
	_refresh()


func _process(_delta: float) -> void:
	_grid.queue_redraw()


func _refresh() -> void:
	var state: Dictionary = session.game_state
	var tempo = state.get("tempo_bpm")
	if tempo is float:
		_beat.update(session.t * tempo / 60.0)
	_info.text = (
		tr("MOLE_SCORE")
		% [int(state.get("hits", 0)), int(state.get("moles_done", 0)), roundi(float(state.get("points", 0)))]
	)
	var roles = state.get("roles")
	if roles is Dictionary and roles.get("column") is float and roles.get("row") is float:
		_roles.text = (
			tr("MOLE_ROLES") % [session.player_name(int(roles["column"])), session.player_name(int(roles["row"]))]
		)


func _draw_grid() -> void:
	var state: Dictionary = session.game_state
	var font := get_theme_default_font()
	var side := minf(_grid.size.x - 560, _grid.size.y - 90)
	var cell := side / 3
	var origin := Vector2((_grid.size.x - side) / 2, 70)
	var columns: Array = state.get("column_poses", []) if state.get("column_poses") is Array else []
	var rows: Array = state.get("row_poses", []) if state.get("row_poses") is Array else []
	var aim: Dictionary = state.get("aim") if state.get("aim") is Dictionary else {}
	var mole: Dictionary = state.get("mole") if state.get("mole") is Dictionary else {}
	var roles: Dictionary = state.get("roles") if state.get("roles") is Dictionary else {}
	var column_colour := Ui.player_colour(int(roles.get("column", 0)))
	var row_colour := Ui.player_colour(int(roles.get("row", 1)))
	for c in columns.size():
		_grid.draw_string(
			font,
			origin + Vector2(c * cell, -16),
			Ui.pose_text(columns[c]),
			HORIZONTAL_ALIGNMENT_CENTER,
			cell,
			34,
			column_colour
		)
	for r in rows.size():
		_grid.draw_string(
			font,
			origin + Vector2(-420, r * cell + cell / 2 + 12),
			Ui.pose_text(rows[r]),
			HORIZONTAL_ALIGNMENT_RIGHT,
			400,
			34,
			row_colour
		)
	for r in 3:
		for c in 3:
			var rect := Rect2(origin + Vector2(c, r) * cell, Vector2(cell, cell)).grow(-10)
			_grid.draw_rect(rect, Ui.PANEL)
			_grid.draw_circle(rect.get_center() + Vector2(0, cell * 0.25), cell * 0.28, Ui.BACKGROUND)
			if mole.get("row") is float and int(mole["row"]) == r and int(mole.get("col", -1)) == c:
				var lift: float = 8.0 * _beat.pulse
				_grid.draw_circle(rect.get_center() + Vector2(0, -lift), cell * 0.3, Ui.ORANGE)
				_grid.draw_circle(
					rect.get_center() + Vector2(-cell * 0.1, -cell * 0.08 - lift), cell * 0.04, Ui.BACKGROUND
				)
				_grid.draw_circle(
					rect.get_center() + Vector2(cell * 0.1, -cell * 0.08 - lift), cell * 0.04, Ui.BACKGROUND
				)
	if aim.get("col") is float:
		var rect := Rect2(origin + Vector2(int(aim["col"]) * cell, 0), Vector2(cell, side)).grow(-4)
		_grid.draw_rect(rect, column_colour, false, 8)
	if aim.get("row") is float:
		var rect := Rect2(origin + Vector2(0, int(aim["row"]) * cell), Vector2(side, cell)).grow(-4)
		_grid.draw_rect(rect, row_colour, false, 8)

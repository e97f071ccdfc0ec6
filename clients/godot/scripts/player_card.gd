extends PanelContainer
## One player's card (scenes/player_card.tscn), the same on the lobby, calibration, exercise and
## rhythm screens: the name in the player's colour and the parts a screen asks for (the join code
## with its QR code, the live skeleton, the calibration bar, the pose, the count, a status line).

const QrCode := preload("res://scripts/qr_code.gd")
const PARTS := ["Qr", "Code", "Skeleton", "Progress", "Pose", "Count", "Status"]

var _modules := []
@onready var title: Label = $Box/Name
@onready var skeleton: Control = $Box/Skeleton
@onready var progress: ProgressBar = $Box/Progress
@onready var pose: Label = $Box/Pose
@onready var count: Label = $Box/Count
@onready var status: Label = $Box/Status
@onready var _qr: Control = $Box/Qr
@onready var _code: Label = $Box/Code


func _ready() -> void:
	_qr.draw.connect(_draw_qr)


## Shows `parts` (names of PARTS) and sizes the skeleton; call it once, after adding the card.
func use(parts: Array, skeleton_size: Vector2) -> void:
	for part in PARTS:
		get_node("Box/" + part).visible = part in parts
	skeleton.custom_minimum_size = skeleton_size


## The join code, large, with a QR code of the capture page's link for the phone's camera.
func show_code(code: String, link: String) -> void:
	_code.text = code.left(8)
	_modules = QrCode.encode(link)
	_qr.queue_redraw()


## The snapshot's player: the name and skeleton in the player's colour (the bar too).
func show_player(player: Dictionary, player_name: String, colour: Color) -> void:
	title.text = player_name
	title.add_theme_color_override("font_color", colour)
	skeleton.show_player(player, colour)
	var fill: StyleBoxFlat = progress.get_theme_stylebox("fill")
	if fill.bg_color != colour:
		fill = fill.duplicate()  # the scene's style box is shared by every card
		fill.bg_color = colour
		progress.add_theme_stylebox_override("fill", fill)


func _draw_qr() -> void:
	if _modules.is_empty():
		return
	var count_with_zone := _modules.size() + 8  # a quiet zone of 4 modules on every side
	var cell := floorf(minf(_qr.size.x, _qr.size.y) / count_with_zone)
	var origin := ((_qr.size - Vector2(cell, cell) * count_with_zone) / 2).floor()
	_qr.draw_rect(Rect2(origin, Vector2(cell, cell) * count_with_zone), Color.WHITE)
	for y in _modules.size():
		for x in _modules.size():
			if _modules[y][x]:
				_qr.draw_rect(Rect2(origin + Vector2(x + 4, y + 4) * cell, Vector2(cell, cell)), Color.BLACK)

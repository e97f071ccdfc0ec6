extends RefCounted
## Shared look of the display: Okabe–Ito colours (safe for colour-blind viewers), large type,
## and a few builders the screens use.

const BACKGROUND := Color("101418")
const PANEL := Color("1f2730")
const TEXT := Color("ffffff")
const MUTED := Color("c8d0d8")
const ORANGE := Color("e69f00")
const SKY_BLUE := Color("56b4e9")
const GREEN := Color("009e73")
const YELLOW := Color("f0e442")
const VERMILLION := Color("d55e00")
const PURPLE := Color("cc79a7")
const PLAYER_COLOURS := [SKY_BLUE, ORANGE, GREEN, YELLOW, PURPLE, VERMILLION]
const HUGE := 96
const LARGE := 72
const MEDIUM := 52
const SMALL := 40


static func player_colour(slot: int) -> Color:
	return PLAYER_COLOURS[posmod(slot, PLAYER_COLOURS.size())]


static func label(text: String, size: int = MEDIUM, colour: Color = TEXT) -> Label:
	var node := Label.new()
	node.text = text
	node.add_theme_font_size_override("font_size", size)
	node.add_theme_color_override("font_color", colour)
	node.horizontal_alignment = HORIZONTAL_ALIGNMENT_CENTER
	node.vertical_alignment = VERTICAL_ALIGNMENT_CENTER
	node.autowrap_mode = TextServer.AUTOWRAP_WORD_SMART
	return node


static func panel(colour: Color = PANEL) -> PanelContainer:
	var node := PanelContainer.new()
	var box := StyleBoxFlat.new()
	box.bg_color = colour
	box.set_corner_radius_all(24)
	box.set_content_margin_all(28)
	node.add_theme_stylebox_override("panel", box)
	return node


static func column(separation: int = 24) -> VBoxContainer:
	var node := VBoxContainer.new()
	node.add_theme_constant_override("separation", separation)
	node.alignment = BoxContainer.ALIGNMENT_CENTER
	return node


static func row(separation: int = 32) -> HBoxContainer:
	var node := HBoxContainer.new()
	node.add_theme_constant_override("separation", separation)
	node.alignment = BoxContainer.ALIGNMENT_CENTER
	return node


static func full(node: Control, margin: int = 60) -> Control:
	node.set_anchors_and_offsets_preset(Control.PRESET_FULL_RECT, Control.PRESET_MODE_MINSIZE, margin)
	return node


## Pose names the server sends -> translation keys ("arms_up" -> "POSE_ARMS_UP").
static func pose_text(pose) -> String:
	return TranslationServer.translate("POSE_" + str(pose).to_upper()) if pose is String else ""


## "1 point", "2 points" (Japanese has one form: both keys say "%d 点").
static func points_text(points: int) -> String:
	return TranslationServer.translate("RESULTS_POINT_ONE" if points == 1 else "RESULTS_POINTS") % points

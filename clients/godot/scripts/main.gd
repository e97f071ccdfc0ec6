extends Control
## The display's root: reads its settings (command line after `--`, or display.cfg), connects to
## the server, and shows the screen the session calls for, with a calm connection banner on top.
## docs/display.md lists the settings.

signal screen_changed(screen: String)

const Ui := preload("res://scripts/ui.gd")
const I18n := preload("res://scripts/i18n.gd")
const SCREENS := {
	"lobby": preload("res://scenes/lobby.tscn"),
	"calibration": preload("res://scenes/calibration.tscn"),
	"countdown": preload("res://scenes/countdown.tscn"),
	"exercise": preload("res://scenes/exercise.tscn"),
	"rhythm": preload("res://scenes/rhythm.tscn"),
	"whack_a_mole": preload("res://scenes/whack_a_mole.tscn"),
	"boccia": preload("res://scenes/boccia.tscn"),
	"results": preload("res://scenes/results.tscn"),
	"message": preload("res://scenes/message.tscn"),
	"pairing": preload("res://scenes/pairing.tscn"),
	"attract": preload("res://scenes/attract.tscn"),
}
const IDLE_SCREENS := ["pairing", "lobby"]  # an attract screen may stand in front of these
const BUNDLED_FONT := "res://fonts/display.ttf"
const FONT_PATHS := [
	"/usr/share/fonts/opentype/ipafont-gothic/ipagp.ttf",
	"/usr/share/fonts/opentype/ipafont-gothic/ipag.ttf",
	"/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc",
	"C:/Windows/Fonts/YuGothM.ttc",
	"C:/Windows/Fonts/meiryo.ttc",
]

var settings := {}
var font_path := ""
var screen := ""
var pairing: Node = null  # kiosk mode: server/realtime/pairing.py's other half
var _current: Control = null
var _banner: Label
var _notice: Label
var _screen_code: Label
var _attract := false
var _idle := []  # the idle screen [name, options] asked for last; empty once another screen was
@onready var connection: Node = $Connection
@onready var session: Node = $SessionState


func _ready() -> void:
	settings = read_settings()
	I18n.install(str(settings.get("lang", "")))
	theme = _theme()
	_banner = Ui.label("", Ui.MEDIUM, Ui.BACKGROUND)
	_notice = Ui.label("", Ui.SMALL, Ui.MUTED)
	_notice.set_anchors_and_offsets_preset(Control.PRESET_BOTTOM_WIDE)
	_notice.offset_top = -90
	_notice.offset_bottom = -20
	add_child(_notice)
	_banner.set_anchors_and_offsets_preset(Control.PRESET_TOP_WIDE, Control.PRESET_MODE_MINSIZE, 0)
	var box := StyleBoxFlat.new()
	box.bg_color = Ui.YELLOW
	box.set_content_margin_all(18)
	_banner.add_theme_stylebox_override("normal", box)
	_banner.visible = false
	add_child(_banner)
	connection.state_changed.connect(_on_connection_state)
	connection.snapshot.connect(session.apply_snapshot)
	connection.subscribed.connect(session.apply_subscribed)
	connection.ignored.connect(_on_ignored)
	session.changed.connect(_on_session_changed)
	if settings.has("record") or settings.has("shots"):
		add_child(preload("res://scripts/probe.gd").new())
	connection.tls_ca = str(settings.get("ca", ""))
	if str(settings.get("server", "")) == "":
		_show("message", {"title": "MSG_NOT_SET_UP", "body": "MSG_NOT_SET_UP_BODY"})
		return
	if int(settings.get("session", 0)) <= 0:  # kiosk: staff attach it from the dashboard
		_start_pairing()
		return
	_show("lobby")
	connection.start(str(settings["server"]), int(settings["session"]), str(settings.get("token", "")))


func _start_pairing() -> void:
	_screen_code = Ui.label("", Ui.SMALL, Ui.MUTED)
	_screen_code.set_anchors_and_offsets_preset(Control.PRESET_TOP_RIGHT, Control.PRESET_MODE_MINSIZE, 24)
	add_child(_screen_code)
	pairing = preload("res://scripts/pairing.gd").new()
	add_child(pairing)
	pairing.paired.connect(_on_paired)
	pairing.attract_changed.connect(_on_attract)
	_show("pairing")
	pairing.start(str(settings["server"]), str(settings.get("ca", "")))


func _on_paired(code: String, session_id: int) -> void:
	_screen_code.text = tr("SCREEN_CODE") % ("%s %s" % [code.left(3), code.substr(3)])
	_screen_code.visible = session_id > 0
	if session_id > 0 and session_id == connection.session_id and connection.state != "":
		return
	connection.stop()
	session.reset()
	if session_id <= 0:
		_show("pairing", {"code": code})
		return
	screen = ""  # a new lobby: the last session's cards carry its join codes
	_show("lobby")
	connection.start(str(settings["server"]), session_id, pairing.key)


## `--key=value` user arguments win over display.cfg's [display] section.
static func read_settings() -> Dictionary:
	var result := {}
	var config := ConfigFile.new()
	for path in ["user://display.cfg", OS.get_executable_path().get_base_dir().path_join("display.cfg")]:
		if config.load(path) == OK and config.has_section("display"):
			for key in config.get_section_keys("display"):
				result[key] = str(config.get_value("display", key))
	for argument in OS.get_cmdline_user_args():
		if argument.begins_with("--") and "=" in argument:
			result[argument.substr(2).get_slice("=", 0)] = argument.get_slice("=", 1)
	return result


func _theme() -> Theme:
	var result := Theme.new()
	result.default_font_size = Ui.MEDIUM
	if ResourceLoader.exists(BUNDLED_FONT):  # placed there before an export (docs/display.md)
		result.default_font = load(BUNDLED_FONT)
		font_path = BUNDLED_FONT
		return result
	for path in FONT_PATHS:
		if FileAccess.file_exists(path):
			var font := FontFile.new()
			if font.load_dynamic_font(path) == OK:
				result.default_font = font
				font_path = path
				break
	return result


## Someone lingers (or left): an idle screen invites them; a game screen stays as it is.
func _on_attract(on: bool) -> void:
	_attract = on
	if not _idle.is_empty():
		_show(_idle[0], _idle[1])


func _on_session_changed() -> void:
	if connection.state == "live" or (session.ended and connection.state != ""):
		var next: String = session.screen()
		if next == "exercise" and SCREENS.has(session.game):
			next = session.game  # a game with a screen of its own that session_state does not name (boccia)
		_show(next)


func _on_connection_state(state: String) -> void:
	_banner.visible = state == "reconnecting"
	_banner.text = tr("CONNECTION_RECONNECTING")
	match state:
		"update":
			_show("message", {"title": "MSG_UPDATE", "body": "MSG_UPDATE_BODY"})
		"refused":
			_show("message", {"title": "MSG_REFUSED", "body": "MSG_REFUSED_BODY"})
		"ended":
			if session.players.is_empty():
				_show("message", {"title": "MSG_ENDED", "body": "MSG_ENDED_BODY"})
			else:
				_show("results")  # the screen the session's end event shows too: not made twice
		"failed":
			_show("message", {"title": "MSG_GAME_FAILED", "body": "MSG_GAME_FAILED_BODY"})


func _on_ignored(_reason: String) -> void:
	_notice.text = tr("NOTICE_NOT_UNDERSTOOD")


func _show(screen_name: String, options: Dictionary = {}) -> void:
	_idle = [screen_name, options] if screen_name in IDLE_SCREENS else []
	if _attract and not _idle.is_empty():
		screen_name = "attract"
		options = {}
	var key := screen_name + str(options.get("title", "")) + str(options.get("code", ""))
	if key == screen:
		return
	screen = key
	if _current != null:
		_current.queue_free()
	_current = SCREENS[screen_name].instantiate()
	_current.set("session", session)
	_current.set("options", options)
	add_child(_current)
	move_child(_current, 0)
	screen_changed.emit(screen_name if screen_name != "message" else str(options["title"]).to_lower())

extends Control
## Boccia with robot balls (docs/boccia.md, "Room snapshot"): the court seen from above in
## proportion, whose turn it is, the end and the points, the last throw's distance to the jack, a
## calm banner while the game waits and gentle messages for what the court reports. Red balls are
## plain discs, blue ones carry a white ring, the jack is white: the shape tells the sides apart
## without their colour. Drawn from game_state; holds no rules. Layout: scenes/boccia.tscn.

const Ui := preload("res://scripts/ui.gd")
const SessionState := preload("res://scripts/session_state.gd")
const SIDES := ["red", "blue"]
const SIDE_COLOURS := {"red": Ui.VERMILLION, "blue": Ui.SKY_BLUE}
const COURT_FLOOR := Color("2b3540")
const DIM := 0.45  # untracked and dead balls
const MIN_BALL_PX := 18.0  # true scale would be ~12 px on a 1080p screen: too small to see from afar
const MESSAGE_S := 8.0
const FADE_S := 1.5
const PAUSE_TEXTS := {
	"court_calibrating": "BOCCIA_PAUSED_COURT_CALIBRATING",
	"camera_frozen": "BOCCIA_PAUSED_CAMERA_FROZEN",
	"camera_dark": "BOCCIA_PAUSED_CAMERA_DARK",
	"robot_unresponsive": "BOCCIA_PAUSED_ROBOT_UNRESPONSIVE",
	"ball_not_seen": "BOCCIA_PAUSED_BALL_NOT_SEEN",
	"ball_not_ready": "BOCCIA_PAUSED_BALL_NOT_READY",
	"jack_off_court": "BOCCIA_PAUSED_JACK_OFF_COURT",
}
const COURT_MESSAGES := {
	"ball_off_court": "BOCCIA_EVENT_BALL_OFF_COURT",
	"ball_on_court": "BOCCIA_EVENT_BALL_ON_COURT",
	"balls_merged": "BOCCIA_EVENT_BALLS_MERGED",
	"ball_lost": "BOCCIA_EVENT_BALL_LOST",
	"ball_found": "BOCCIA_EVENT_BALL_FOUND",
	"robot_recovered": "BOCCIA_EVENT_ROBOT_RECOVERED",
	"camera_recovered": "BOCCIA_EVENT_CAMERA_RECOVERED",
}
const ROOM_MESSAGES := {
	"boccia_ball_out": "BOCCIA_EVENT_BALL_OFF_COURT",
	"boccia_court_failed": "BOCCIA_EVENT_COURT_FAILED",
	"boccia_ball_forfeited": "BOCCIA_EVENT_BALL_FORFEITED",
	"boccia_jack_replaced": "BOCCIA_EVENT_JACK_REPLACED",
}

var session: Node
var options := {}
var shown := {}  # what the screen says now (the test probe records it)
var _side_labels := {}  # side -> {"title", "total", "ends", "left"}
var _seen_seq := -1
var _message_at := -1000.0
@onready var _headline: Label = $Page/Headline
@onready var _subline: Label = $Page/Subline
@onready var _court: Control = $Page/Body/Court
@onready var _end: Label = $Page/Body/Sidebar/End
@onready var _closest: Label = $Page/Body/Sidebar/Closest
@onready var _last: Label = $Page/Body/Sidebar/Last
@onready var _message: Label = $Page/Message
@onready var _banner: PanelContainer = $Page/Body/Court/Banner
@onready var _banner_text: Label = $Page/Body/Court/Banner/Text


func _ready() -> void:
	_court.draw.connect(_draw_court)
	_court.resized.connect(_place_banner)
	for side in SIDES:
		var lines := get_node("Page/Body/Sidebar/%s/Lines" % side.capitalize())
		var symbol: Control = lines.get_node("Head/Symbol")
		symbol.draw.connect(func(): _draw_ball(symbol, symbol.size / 2, 26.0, side, 1.0, false))
		_side_labels[side] = {
			"title": lines.get_node("Head/Title"),
			"total": lines.get_node("Total"),
			"ends": lines.get_node("Ends"),
			"left": lines.get_node("Left"),
		}
	session.changed.connect(_refresh)
	_refresh()


func _process(_delta: float) -> void:
	var age := Time.get_ticks_msec() / 1000.0 - _message_at
	_message.modulate.a = clampf((MESSAGE_S - age) / FADE_S, 0.0, 1.0)  # a slow fade, never a blink
	if age > MESSAGE_S and shown.get("message", "") != "":
		shown["message"] = ""
		_message.text = ""


func _refresh() -> void:
	var state: Dictionary = session.game_state
	_headline_texts(state)
	var end_no := _int(state.get("end"))
	_end.text = tr("BOCCIA_END_OF") % [end_no, _int(state.get("ends"))] if end_no > 0 else ""
	var sides := _dict(state.get("sides"))
	var totals := _dict(state.get("totals"))
	var per_end := {"red": [], "blue": []}
	for entry in _list(state.get("ends_scored")):
		if entry is Dictionary:
			for side in SIDES:
				per_end[side].append(str(_int(_dict(entry.get("points")).get(side))))
	for side in SIDES:
		var labels: Dictionary = _side_labels[side]
		var players := _list(_dict(sides.get(side)).get("participants")).map(
			func(name): return SessionState.short_name(str(name))
		)
		labels["title"].text = tr("BOCCIA_SIDE_" + side.to_upper())
		if not players.is_empty():
			labels["title"].text += " · " + ", ".join(players)
		labels["total"].text = tr("BOCCIA_POINTS") % _int(totals.get(side))
		labels["ends"].text = tr("BOCCIA_PER_END") % " · ".join(per_end[side]) if not per_end[side].is_empty() else ""
		var left = _dict(sides.get(side)).get("balls_left")
		labels["left"].text = tr("BOCCIA_BALLS_LEFT") % int(left) if left is float and end_no > 0 else ""
		labels["ends"].visible = labels["ends"].text != ""
		labels["left"].visible = labels["left"].text != ""
	_closest.text = _closest_text(_dict(state.get("closest")))
	_last.text = _last_throw_text(_dict(state.get("last_throw")))
	_banner_text.text = _pause_text(state)
	_banner.visible = _banner_text.text != ""
	_place_banner()
	_take_events(_list(state.get("events")))
	shown["headline"] = _headline.text
	shown["subline"] = _subline.text
	shown["end"] = _end.text
	for side in SIDES:
		var labels: Dictionary = _side_labels[side]
		shown[side] = "%s | %s | %s" % [labels["title"].text, labels["total"].text, labels["ends"].text]
	shown["closest"] = _closest.text
	shown["last_throw"] = _last.text
	shown["banner"] = _banner_text.text
	shown["balls"] = _ball_summary(state)
	_court.queue_redraw()


func _headline_texts(state: Dictionary) -> void:
	var stage := str(state.get("stage", ""))
	var turn := _dict(state.get("turn"))
	_headline.add_theme_color_override("font_color", Ui.TEXT)
	_subline.text = ""
	if stage in ["throw", "rolling"] and not turn.is_empty():
		var side := str(turn.get("side", ""))
		var name := SessionState.short_name(str(turn.get("participant", "")))
		if name == "":
			name = tr("PLAYER_UNKNOWN")
		_headline.text = tr("BOCCIA_TURN_JACK" if turn.get("jack") == true else "BOCCIA_TURN") % name
		_headline.add_theme_color_override("font_color", SIDE_COLOURS.get(side, Ui.TEXT))
		if stage == "rolling":
			_subline.text = tr("BOCCIA_ROLLING")
		elif turn.get("jack") == true:
			_subline.text = tr("BOCCIA_SWING_JACK")
		else:
			_subline.text = tr("BOCCIA_SWING") % _side_name(side)
		return
	match stage:
		"setup":
			_headline.text = tr("BOCCIA_SETUP")
		"replacing_jack", "jack_off_court":
			_headline.text = tr("BOCCIA_REPLACING_JACK")
		"end_over":
			_headline.text = _end_result_text(_list(state.get("ends_scored")))
		"over":
			var winner = state.get("winner")
			if winner in SIDES:
				_headline.text = tr("BOCCIA_WINNER") % _side_name(winner)
				_headline.add_theme_color_override("font_color", SIDE_COLOURS[winner])
			else:
				_headline.text = tr("BOCCIA_DRAW")
			_subline.text = tr("BOCCIA_WELL_PLAYED")
		_:
			_headline.text = tr("BOCCIA_WAITING")


func _end_result_text(ends_scored: Array) -> String:
	var last = ends_scored.back() if not ends_scored.is_empty() else null
	if not last is Dictionary or not last.get("side") in SIDES:
		return tr("BOCCIA_END_NO_POINTS")
	var side: String = last["side"]
	return tr("BOCCIA_END_SCORED") % [_side_name(side), _int(_dict(last.get("points")).get(side))]


func _closest_text(closest: Dictionary) -> String:
	var side = closest.get("side")
	if side == "tie":
		return tr("BOCCIA_CLOSEST_TIE")
	if side in SIDES and closest.get("distance_m") is float:
		return tr("BOCCIA_CLOSEST") % [_side_name(side), _centimetres(closest["distance_m"])]
	return ""


func _last_throw_text(last: Dictionary) -> String:
	if last.is_empty():
		return ""
	var name := SessionState.short_name(str(last.get("participant", "")))
	if last.get("dead") == true:
		return tr("BOCCIA_LAST_THROW_DEAD") % name
	if last.get("jack") == true:
		return tr("BOCCIA_LAST_THROW_JACK") % name
	if last.get("distance_m") is float:
		return tr("BOCCIA_LAST_THROW") % [name, _centimetres(last["distance_m"])]
	return tr("BOCCIA_LAST_THROW_ROLLING") % name


func _pause_text(state: Dictionary) -> String:
	var reason = state.get("paused_reason")
	if reason is String:
		var key: String = PAUSE_TEXTS.get(reason, "BOCCIA_PAUSED_OTHER")
		var text := tr(key)
		if "%s" in text:
			text = _sentence(text % _ball_name(str(state.get("paused_robot", ""))))
		return tr("BOCCIA_PAUSED") + "\n" + text
	if state.get("staff_paused") == true:
		return tr("BOCCIA_PAUSED") + "\n" + tr("BOCCIA_PAUSED_STAFF")
	if state.get("paused") == true:
		return tr("BOCCIA_PAUSED") + "\n" + tr("BOCCIA_PAUSED_PLAYERS")
	return ""


func _take_events(events: Array) -> void:
	var newest := _seen_seq
	var lines := []  # several at once (a ball knocked out of sight): all of them, on one line
	for event in events:
		if not (event is Dictionary and event.get("game_seq") is float):
			continue
		var seq := int(event["game_seq"])
		newest = maxi(newest, seq)
		if _seen_seq < 0 or seq <= _seen_seq:
			continue  # shown already, or from before this screen
		var text := _event_text(event)
		if text != "" and not text in lines:
			lines.append(text)
	if not lines.is_empty():
		_message.text = "  ·  ".join(lines)
		_message_at = Time.get_ticks_msec() / 1000.0
		shown["message"] = _message.text
	_seen_seq = maxi(newest, 0)


func _event_text(event: Dictionary) -> String:
	var data := _dict(event.get("data"))
	var key := ""
	if event.get("kind") == "boccia_court":
		key = COURT_MESSAGES.get(str(data.get("code", "")), "")
	else:
		key = ROOM_MESSAGES.get(str(event.get("kind", "")), "")
	if key == "":
		return ""
	var text := tr(key)
	if "%s" in text:
		var robots := _list(data.get("robots"))
		text = _sentence(text % _ball_name(str(robots[0]) if not robots.is_empty() else str(data.get("robot", ""))))
	return text


func _place_banner() -> void:
	if _banner == null:
		return
	var view := _vector(_dict(session.game_state.get("court")).get("view_m"), Vector2(3.2, 2.4))
	var width := minf(view.x * minf(_court.size.x / view.x, _court.size.y / view.y) - 60, 1000)
	_banner.custom_minimum_size = Vector2(width, 0)
	_banner_text.custom_minimum_size = Vector2(width - 56, 0)
	_banner.reset_size()
	_banner.position = (_court.size - _banner.size) / 2


func _draw_court() -> void:
	var state: Dictionary = session.game_state
	var court := _dict(state.get("court"))
	var view := _vector(court.get("view_m"), Vector2(3.2, 2.4))
	var px_per_m := minf(_court.size.x / view.x, _court.size.y / view.y)
	var origin := (_court.size - view * px_per_m) / 2
	_court.draw_rect(Rect2(origin, view * px_per_m), Ui.PANEL)
	var bounds := _list(court.get("bounds_m"))
	if bounds.size() == 4 and bounds.all(func(v): return v is float):
		var rect := Rect2(
			origin + Vector2(bounds[0], bounds[1]) * px_per_m,
			Vector2(bounds[2] - bounds[0], bounds[3] - bounds[1]) * px_per_m
		)
		_court.draw_rect(rect, COURT_FLOOR)
		_court.draw_rect(rect, Ui.MUTED, false, 4)
	var cross := _vector(court.get("cross_m"), Vector2(-1, -1))
	if cross.x >= 0:
		var c := origin + cross * px_per_m
		_court.draw_line(c - Vector2(18, 0), c + Vector2(18, 0), Ui.MUTED, 3)
		_court.draw_line(c - Vector2(0, 18), c + Vector2(0, 18), Ui.MUTED, 3)
	var radius := maxf(_number(court.get("ball_radius_m"), 0.0365) * px_per_m, MIN_BALL_PX)
	var jack := _dict(state.get("jack"))
	var jack_at := _vector(jack.get("position"), Vector2(-1, -1))
	var last := _dict(state.get("last_throw"))
	for ball in _list(state.get("balls")):
		if not ball is Dictionary:
			continue
		var at := _vector(ball.get("position"), Vector2(-1, -1))
		if at.x < 0:
			continue  # never seen: nowhere to draw it
		var p := origin + at * px_per_m
		var faded: bool = ball.get("tracked") != true or ball.get("dead") == true
		if ball.get("robot") == last.get("robot") and last.get("distance_m") is float and jack_at.x >= 0:
			_court.draw_line(p, origin + jack_at * px_per_m, Color(Ui.YELLOW, 0.7), 3)
			_court.draw_arc(p, radius + 8, 0, TAU, 48, Ui.YELLOW, 4)
		_draw_ball(_court, p, radius, str(ball.get("side", "")), DIM if faded else 1.0, ball.get("dead") == true)
	if jack_at.x >= 0:
		_draw_ball(
			_court, origin + jack_at * px_per_m, radius, "jack", DIM if jack.get("tracked") != true else 1.0, false
		)


## Red: a plain disc; blue: a disc with a white ring; the jack: white with a dark ring. Dead: crossed.
func _draw_ball(canvas: Control, at: Vector2, radius: float, side: String, alpha: float, dead: bool) -> void:
	var fill: Color = SIDE_COLOURS.get(side, Ui.TEXT)
	canvas.draw_circle(at, radius + 3, Color(Ui.BACKGROUND, alpha))
	canvas.draw_circle(at, radius, Color(fill, alpha))
	if side == "blue":
		canvas.draw_arc(at, radius * 0.55, 0, TAU, 32, Color(Ui.TEXT, alpha), maxf(3, radius * 0.22))
	elif side == "jack":
		canvas.draw_arc(at, radius * 0.7, 0, TAU, 32, Color(Ui.BACKGROUND, alpha), maxf(2, radius * 0.12))
	if dead:
		var d := Vector2(radius, radius) * 0.8
		canvas.draw_line(at - d, at + d, Color(Ui.TEXT, 0.8), 4)
		canvas.draw_line(at + Vector2(d.x, -d.y), at - Vector2(d.x, -d.y), Color(Ui.TEXT, 0.8), 4)


# "jack:shown,red1:dimmed,…": the balls drawn and how, for the test probe.
func _ball_summary(state: Dictionary) -> String:
	var parts := []
	for ball in [_dict(state.get("jack"))] + _list(state.get("balls")):
		if ball is Dictionary and ball.get("position") is Array:
			var faded: bool = ball.get("tracked") != true or ball.get("dead") == true
			parts.append("%s:%s" % [ball.get("robot", "?"), "dimmed" if faded else "shown"])
	return ",".join(parts)


func _side_name(side: String) -> String:
	return tr("BOCCIA_SIDE_" + side.to_upper()) if side in SIDES else tr("PLAYER_UNKNOWN")


func _ball_name(robot: String) -> String:
	if robot == "jack":
		return tr("BOCCIA_JACK")
	var side := robot.rstrip("0123456789")
	if side in SIDES:
		return tr("BOCCIA_BALL") % [_side_name(side), int(robot.substr(side.length()))]
	return tr("BOCCIA_A_BALL")


static func _sentence(text: String) -> String:
	return text.left(1).to_upper() + text.substr(1)


func _centimetres(metres: float) -> String:
	return tr("BOCCIA_CM") % roundi(metres * 100)


static func _vector(value, default: Vector2) -> Vector2:
	if value is Array and value.size() == 2 and value[0] is float and value[1] is float:
		return Vector2(value[0], value[1])
	return default


static func _number(value, default: float) -> float:
	return value if value is float and is_finite(value) else default


static func _int(value) -> int:
	return int(value) if value is float and is_finite(value) else 0


static func _dict(value) -> Dictionary:
	return value if value is Dictionary else {}


static func _list(value) -> Array:
	return value if value is Array else []

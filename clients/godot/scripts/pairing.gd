extends Node
## Kiosk mode (docs/display.md): a display started with only the server's address asks the server
## for a pairing code with this PC's own key (kept in user://), and learns which session staff
## attached it to — asking again every few seconds, so that staff can move it to the next session.

signal paired(code: String, session: int)  # session 0: not attached yet
signal attract_changed(on: bool)  # someone lingers in front of the screen (a depth watcher says so)

const POLL_S := 3.0
const KEY_FILE := "user://display-key"

var key := ""
var code := ""
var session_id := -1
var attract := false
var _url := ""
var _http: HTTPRequest


func start(server_url: String, tls_ca: String) -> void:
	var base := server_url.replace("wss://", "https://").replace("ws://", "http://").trim_suffix("/")
	_url = base + "/api/displays/pair"
	key = _own_key()
	_http = HTTPRequest.new()
	_http.timeout = 10.0
	add_child(_http)
	if tls_ca != "" and _url.begins_with("https://"):
		var certificate := X509Certificate.new()
		if certificate.load(tls_ca) == OK:
			_http.set_tls_options(TLSOptions.client(certificate))
	_http.request_completed.connect(_on_answer)
	_ask()


func _ask() -> void:
	var body := JSON.stringify({"key": key})
	if _http.request(_url, ["Content-Type: application/json"], HTTPClient.METHOD_POST, body) != OK:
		get_tree().create_timer(POLL_S).timeout.connect(_ask)


func _on_answer(result: int, status: int, _headers: PackedStringArray, body: PackedByteArray) -> void:
	if result == HTTPRequest.RESULT_SUCCESS and status == 200:
		var answer = JSON.parse_string(body.get_string_from_utf8())
		if answer is Dictionary and answer.get("code") is String:
			var session := int(answer["session"]) if answer.get("session") is float else 0
			if answer["code"] != code or session != session_id:
				code = answer["code"]
				session_id = session
				paired.emit(code, session)
			if (answer.get("attract") == true) != attract:
				attract = not attract
				attract_changed.emit(attract)
	get_tree().create_timer(POLL_S).timeout.connect(_ask)


## This PC's key: random, made once and kept, so a restarted display keeps its pairing.
static func _own_key() -> String:
	var file := FileAccess.open(KEY_FILE, FileAccess.READ)
	if file != null:
		var saved := file.get_as_text().strip_edges()
		if saved.length() >= 20:
			return saved
	var made := Crypto.new().generate_random_bytes(24).hex_encode()
	file = FileAccess.open(KEY_FILE, FileAccess.WRITE)
	if file != null:
		file.store_string(made)
	return made

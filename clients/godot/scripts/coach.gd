extends Node
## The coach figure's movement (docs/display.md): the session's exercise template as arm angles
## over time, fetched once from the server's /api/templates/NAME/motion, so the exercise screen can
## show what to do (issue 18: staff had to demonstrate every movement).

signal loaded

var title := ""
var fps := 15.0
var frames: Array = []
var _http: HTTPRequest


func fetch(server_url: String, template: String, tls_ca: String) -> void:
	var base := server_url.replace("wss://", "https://").replace("ws://", "http://").trim_suffix("/")
	_http = HTTPRequest.new()
	_http.timeout = 10.0
	add_child(_http)
	if tls_ca != "" and base.begins_with("https://"):
		var certificate := X509Certificate.new()
		if certificate.load(tls_ca) == OK:
			_http.set_tls_options(TLSOptions.client(certificate))
	_http.request_completed.connect(_on_answer)
	_http.request("%s/api/templates/%s/motion" % [base, template.uri_encode()])


## Both arms' angles at time `t` (seconds), looping; null before the movement has arrived.
func angles_at(t: float):
	if frames.is_empty():
		return null
	return frames[posmod(int(t * fps), frames.size())]


func _on_answer(result: int, status: int, _headers: PackedStringArray, body: PackedByteArray) -> void:
	if result != HTTPRequest.RESULT_SUCCESS or status != 200:
		return
	var answer = JSON.parse_string(body.get_string_from_utf8())
	if not answer is Dictionary or not answer.get("angles") is Array or answer["angles"].is_empty():
		return
	var titles: Dictionary = answer.get("title") if answer.get("title") is Dictionary else {}
	var lang := TranslationServer.get_locale().left(2)
	title = str(titles.get(lang, titles.get("en", answer.get("name", ""))))
	fps = float(answer["fps"]) if answer.get("fps") is float and answer["fps"] > 0 else 15.0
	frames = answer["angles"]
	loaded.emit()

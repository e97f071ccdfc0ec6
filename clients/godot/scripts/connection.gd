extends Node
## The display's WebSocket to the server's /ws/display (docs/protocol.md): subscribes with the
## session id and display token, turns every message into a signal, reconnects on its own with
## back-off and resumes from the last event seq it saw.

signal state_changed(state: String)  # "connecting", "live", "reconnecting", "ended", "failed", "update", "refused"
signal subscribed(message: Dictionary)
signal snapshot(message: Dictionary)
signal ignored(reason: String)  # a message the display does not understand (logged, not shown)

const Protocol := preload("res://scripts/protocol.gd")  # generated from server/protocol/
const BACKOFF_S := [1.0, 2.0, 4.0, 8.0, 15.0]
## Snapshots come at a steady rate: this long without any message means the network is gone
## (a dropped Wi-Fi may never close the socket).
const SILENT_S := 5.0

var url := ""
var session_id := 0
var token := ""
## The centre's CA certificate (PEM, `ca` setting): wss:// is then trusted through it alone.
var tls_ca := ""
var last_seq := 0
var state := ""
var _socket: WebSocketPeer = null
var _attempt := 0
var _subscribed := false
var _retry: Timer
var _last_heard_ms := 0
var _game_failed := false  # the server said `game_failed`: its 4011 close is not a normal end


func _ready() -> void:
	_retry = Timer.new()
	_retry.one_shot = true
	_retry.timeout.connect(_open)
	add_child(_retry)
	set_process(false)


func start(server_url: String, session: int, display_token: String) -> void:
	url = server_url.trim_suffix("/") + "/ws/display"
	session_id = session
	token = display_token
	_set_state("connecting")
	_open()


## Forget the session (a kiosk display moved to another one by staff).
func stop() -> void:
	_retry.stop()
	set_process(false)
	if _socket != null:
		_socket.close()
	_socket = null
	last_seq = 0
	_attempt = 0
	state = ""


func _open() -> void:
	_socket = WebSocketPeer.new()
	_socket.inbound_buffer_size = 1 << 22
	_subscribed = false
	_last_heard_ms = Time.get_ticks_msec()
	if _socket.connect_to_url(url, _tls_options()) != OK:
		_lost(0)
		return
	set_process(true)


func _tls_options() -> TLSOptions:
	if tls_ca == "" or not url.begins_with("wss://"):
		return null
	var certificate := X509Certificate.new()
	if certificate.load(tls_ca) != OK:
		push_warning("cannot read the CA certificate %s; using the system's" % tls_ca)
		return null
	return TLSOptions.client(certificate)


func _process(_delta: float) -> void:
	_socket.poll()
	var ready_state := _socket.get_ready_state()
	if ready_state == WebSocketPeer.STATE_OPEN and not _subscribed:
		_send_subscribe()
	# Read what arrived even when the server has closed since: its last snapshot comes right before.
	while _socket.get_available_packet_count() > 0 and state != "update":
		_last_heard_ms = Time.get_ticks_msec()
		_handle(_socket.get_packet().get_string_from_utf8())
	if ready_state == WebSocketPeer.STATE_CLOSED:
		set_process(false)
		# What arrived with the close may be gone; the close reason is the server's error code.
		_game_failed = _game_failed or _socket.get_close_reason() == Protocol.ERROR_GAME_FAILED
		_lost(_socket.get_close_code())
	elif Time.get_ticks_msec() - _last_heard_ms > SILENT_S * 1000:
		set_process(false)
		_socket.close()
		_lost(0)


func _send_subscribe() -> void:
	var message := {"type": "subscribe", "v": Protocol.PROTOCOL_VERSION, "session": session_id, "token": token}
	if last_seq > 0:
		message["last_seq"] = last_seq
	_socket.send_text(JSON.stringify(message))
	_subscribed = true


func _handle(text: String) -> void:
	var json := JSON.new()
	var message = json.data if json.parse(text) == OK else null
	if not message is Dictionary or not message.get("type") is String:
		ignored.emit("not a JSON object with a type")
		return
	if message.get("v") is float and int(message["v"]) > Protocol.PROTOCOL_VERSION:
		_set_state("update")
		_socket.close(Protocol.CLOSE_NORMAL, "protocol version")
		return
	match message["type"]:
		"subscribed":
			_attempt = 0
			subscribed.emit(message)  # first: the lobby needs the join codes it brings
			_set_state("live")
		"snapshot":
			if not message.get("players") is Array or not message.get("events", []) is Array:
				ignored.emit("a snapshot without a list of players or events")
				return
			for event in message.get("events", []):
				if event is Dictionary and event.get("seq") is float:
					last_seq = maxi(last_seq, int(event["seq"]))
			snapshot.emit(message)
		"error":
			if message.get("code") == Protocol.ERROR_PROTOCOL_VERSION:
				_set_state("update")
			elif message.get("code") == Protocol.ERROR_GAME_FAILED:
				_game_failed = true
		"pong":
			pass
		_:
			ignored.emit("unknown message type %s" % str(message["type"]).left(40))


func _lost(close_code: int) -> void:
	if state in ["update", "ended", "failed"]:
		return
	if close_code == Protocol.CLOSE_PROTOCOL_VERSION:
		_set_state("update")
		return
	if close_code == Protocol.CLOSE_SESSION_ENDED:
		_set_state("failed" if _game_failed else "ended")
		return
	if close_code == Protocol.CLOSE_AUTH_FAILED:
		_set_state("refused")
		return
	_set_state("reconnecting")
	_retry.start(BACKOFF_S[mini(_attempt, BACKOFF_S.size() - 1)])
	_attempt += 1


func _set_state(new_state: String) -> void:
	if new_state != state:
		state = new_state
		state_changed.emit(new_state)

extends Control
## Lobby: who has joined (cameras, a live skeleton), and for each player slot its join code,
## large, with a QR code of the capture page link for the phone. Layout: scenes/lobby.tscn.

const Ui := preload("res://scripts/ui.gd")
const PlayerCard := preload("res://scenes/player_card.tscn")

var session: Node
var options := {}
var shown := {}  # what the screen says now (the test probe records it)
var _cards := {}  # slot -> player_card.gd
@onready var _row: HBoxContainer = $Page/Row


func _ready() -> void:
	session.changed.connect(_refresh)
	_refresh()


## Join codes come from the server's `subscribed` (one per slot), or the display's `codes=` setting.
func _codes() -> Array:
	var text := str(get_parent().get("settings").get("codes", ""))
	if text.is_empty():
		return session.join_codes.map(func(c): return str(c))
	return Array(text.split(",", false)).map(func(c): return c.strip_edges())


func _refresh() -> void:
	var codes := _codes()
	var slots: Array = session.players.keys()
	for slot in codes.size():
		if slot not in slots:
			slots.append(slot)
	slots.sort()
	var names := []
	for slot in slots.slice(0, 6):
		if not _cards.has(slot):
			_cards[slot] = _card(codes[slot] if slot < codes.size() else "")
		var player: Dictionary = session.players.get(slot, {})
		var card: Node = _cards[slot]
		var known: String = session.player_names[slot] if slot < session.player_names.size() else ""
		var title: String = player.get("participant", known if known != "" else tr("PLAYER_N") % (slot + 1))
		card.show_player(player, title, session.colour_of(slot))
		names.append(card.title.text)
		var cameras: Array = player.get("cameras", [])
		if player.get("connected", false):
			card.status.text = tr("LOBBY_JOINED") % cameras.size()
		else:
			card.status.text = tr("LOBBY_WAITING")
		if player.has("participant"):
			shown["colour_%d" % slot] = session.colour_of(slot).to_html(false)
	shown["names"] = ", ".join(names)


func _card(code: String) -> Node:
	var card := PlayerCard.instantiate()
	_row.add_child(card)
	card.use(["Qr", "Code", "Skeleton", "Status"] if code != "" else ["Skeleton", "Status"], Vector2(260, 170))
	card.status.add_theme_color_override("font_color", Ui.MUTED)
	if code != "":
		card.show_code(code, _link(code))
	return card


func _link(code: String) -> String:
	var base := str(get_parent().get("settings").get("server", "")).replace("wss://", "https://")
	base = base.replace("ws://", "http://").trim_suffix("/")
	return "%s/capture?code=%s" % [base, code.uri_encode()]

extends Control
## Lobby: who has joined (cameras, a live skeleton), and for each player slot its join code,
## large, with a QR code of the capture page link for the phone.

const Ui := preload("res://scripts/ui.gd")
const QrCode := preload("res://scripts/qr_code.gd")
const Skeleton := preload("res://scripts/skeleton.gd")

var session: Node
var options := {}
var shown := {}  # what the screen says now (the test probe records it)
var _cards := {}  # slot -> {"status": Label, "skeleton": Control}
var _row: HBoxContainer


func _ready() -> void:
	var page := Ui.column(36)
	add_child(Ui.full(page))
	page.add_child(Ui.label(tr("LOBBY_TITLE"), Ui.LARGE))
	page.add_child(Ui.label(tr("LOBBY_HOW"), Ui.SMALL, Ui.MUTED))
	_row = Ui.row(40)
	_row.size_flags_vertical = Control.SIZE_EXPAND_FILL
	page.add_child(_row)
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
			_cards[slot] = _card(slot, codes[slot] if slot < codes.size() else "")
		var player: Dictionary = session.players.get(slot, {})
		var card: Dictionary = _cards[slot]
		var known: String = session.player_names[slot] if slot < session.player_names.size() else ""
		card["name"].text = player.get("participant", known if known != "" else tr("PLAYER_N") % (slot + 1))
		names.append(card["name"].text)
		var cameras: Array = player.get("cameras", [])
		if player.get("connected", false):
			card["status"].text = tr("LOBBY_JOINED") % cameras.size()
		else:
			card["status"].text = tr("LOBBY_WAITING")
		card["name"].add_theme_color_override("font_color", session.colour_of(slot))
		card["skeleton"].show_player(player, session.colour_of(slot))
		if player.has("participant"):
			shown["colour_%d" % slot] = session.colour_of(slot).to_html(false)
	shown["names"] = ", ".join(names)


func _card(slot: int, code: String) -> Dictionary:
	var panel := Ui.panel()
	panel.custom_minimum_size = Vector2(440, 0)
	_row.add_child(panel)
	var box := Ui.column(16)
	panel.add_child(box)
	var title := Ui.label("", Ui.MEDIUM, Ui.player_colour(slot))
	title.custom_minimum_size = Vector2(360, 0)
	box.add_child(title)
	if code != "":
		var qr := Control.new()
		qr.custom_minimum_size = Vector2(260, 260)
		var link := _link(code)
		var modules := QrCode.encode(link)
		qr.draw.connect(_draw_qr.bind(qr, modules))
		box.add_child(qr)
		box.add_child(Ui.label(code.left(8), Ui.HUGE, Ui.YELLOW))
	var skeleton := Skeleton.new()
	skeleton.custom_minimum_size = Vector2(260, 170)
	box.add_child(skeleton)
	var status := Ui.label("", Ui.SMALL, Ui.MUTED)
	box.add_child(status)
	return {"name": title, "status": status, "skeleton": skeleton}


func _link(code: String) -> String:
	var base := str(get_parent().get("settings").get("server", "")).replace("wss://", "https://")
	base = base.replace("ws://", "http://").trim_suffix("/")
	return "%s/capture?code=%s" % [base, code.uri_encode()]


func _draw_qr(node: Control, modules: Array) -> void:
	var count := modules.size() + 8  # a quiet zone of 4 modules on every side
	var cell := floorf(minf(node.size.x, node.size.y) / count)
	var origin := ((node.size - Vector2(cell, cell) * count) / 2).floor()
	node.draw_rect(Rect2(origin, Vector2(cell, cell) * count), Color.WHITE)
	for y in modules.size():
		for x in modules.size():
			if modules[y][x]:
				node.draw_rect(Rect2(origin + Vector2(x + 4, y + 4) * cell, Vector2(cell, cell)), Color.BLACK)

extends Control
## The kiosk display waiting for staff: its pairing code, large, and where to type it.

const Ui := preload("res://scripts/ui.gd")

var session: Node
var options := {}


func _ready() -> void:
	var page := Ui.column(48)
	add_child(Ui.full(page, 120))
	var code := str(options.get("code", ""))
	if code == "":
		page.add_child(Ui.label(tr("PAIRING_WAITING"), Ui.LARGE, Ui.SKY_BLUE))
		return
	page.add_child(Ui.label(tr("PAIRING_TITLE"), Ui.LARGE, Ui.SKY_BLUE))
	var digits := Ui.label("%s %s" % [code.left(3), code.substr(3)], 200, Ui.YELLOW)
	digits.name = "PairingCode"
	page.add_child(digits)
	var body := Ui.label(tr("PAIRING_BODY"), Ui.MEDIUM)
	body.custom_minimum_size = Vector2(1400, 0)
	page.add_child(body)

extends Control
## The kiosk display waiting for staff: its pairing code, large, and where to type it. Layout:
## scenes/pairing.tscn.

var session: Node
var options := {}


func _ready() -> void:
	var code := str(options.get("code", ""))
	$Page/Title.text = tr("PAIRING_TITLE" if code != "" else "PAIRING_WAITING")
	$Page/PairingCode.text = "%s %s" % [code.left(3), code.substr(3)]
	$Page/PairingCode.visible = code != ""
	$Page/Body.visible = code != ""

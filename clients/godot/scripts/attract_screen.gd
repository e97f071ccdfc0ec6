extends Control
## An idle big screen inviting whoever lingers in front of it (a depth watcher says someone is
## "interested", docs/depth.md): a warm sentence, large, and how to start. Nothing flashes.

const Ui := preload("res://scripts/ui.gd")

var session: Node
var options := {}


func _ready() -> void:
	var page := Ui.column(64)
	add_child(Ui.full(page, 120))
	var title := Ui.label(tr("ATTRACT_TITLE"), 150, Ui.YELLOW)
	title.name = "AttractTitle"
	page.add_child(title)
	var body := Ui.label(tr("ATTRACT_BODY"), Ui.LARGE, Ui.SKY_BLUE)
	body.custom_minimum_size = Vector2(1500, 0)
	page.add_child(body)

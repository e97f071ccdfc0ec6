extends Control
## A calm full-screen message: please update, not set up, refused, ended.

const Ui := preload("res://scripts/ui.gd")

var session: Node
var options := {}


func _ready() -> void:
	var page := Ui.column(48)
	add_child(Ui.full(page, 120))
	page.add_child(Ui.label(tr(str(options.get("title", ""))), Ui.LARGE, Ui.SKY_BLUE))
	var body := Ui.label(tr(str(options.get("body", ""))), Ui.MEDIUM)
	body.custom_minimum_size = Vector2(1400, 0)
	page.add_child(body)

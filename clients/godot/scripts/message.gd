extends Control
## A calm full-screen message: please update, not set up, refused, ended. Layout:
## scenes/message.tscn.

var session: Node
var options := {}


func _ready() -> void:
	$Page/Title.text = tr(str(options.get("title", "")))
	$Page/Body.text = tr(str(options.get("body", "")))

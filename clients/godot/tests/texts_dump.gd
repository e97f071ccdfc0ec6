extends SceneTree
## Test entry point (tests/e2e/test_godot_texts.py): prints the points texts for the counts given
## as user arguments, one a line, in the language of the first argument.


func _init() -> void:
	var arguments := OS.get_cmdline_user_args()
	preload("res://scripts/i18n.gd").install(arguments[0])
	for count in arguments.slice(1):
		print("TEXT:" + preload("res://scripts/ui.gd").points_text(int(count)))
	quit()

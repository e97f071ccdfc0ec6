extends SceneTree
## Test entry point (tests/e2e/test_godot_qr.py): prints the QR matrix of each `TEXT|MASK` user
## argument as rows of 0/1, one blank line between codes.


func _init() -> void:
	for argument in OS.get_cmdline_user_args():
		var text := argument.get_slice("|", 0)
		var mask := int(argument.get_slice("|", 1))
		for row in preload("res://scripts/qr_code.gd").encode(text, mask):
			print("".join(row.map(func(dark): return "1" if dark else "0")))
		print("")
	quit()

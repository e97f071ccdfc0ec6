extends Control
## A player's upper body as the server sees it, drawn from the snapshot's arm angles
## (docs/estimation.md: per arm θ1..θ4; left arm R = Rz(−θ3)·Rx(−θ2)·Ry(−θ1)·Rx(−θ4) acting on
## "down"; the right arm is its mirror image). Mirrored like a looking-glass: the player's left
## arm is on the screen's left.

const UPPER := 0.21
const FORE := 0.19
const SHOULDER := 0.1
const DOWN := Vector3(0, -1, 0)
const T_POSE := [[0.0, 0.0, PI / 2, 0.0], [0.0, 0.0, -PI / 2, 0.0]]

var angles = null
var colour := Color.WHITE
## Drawn faintly while the server has no angles: null (arms hanging) or a pose to show, e.g. T_POSE.
var guide = null


func show_angles(new_angles, new_colour: Color) -> void:
	angles = new_angles if _valid(new_angles) else null
	colour = new_colour
	queue_redraw()


func _draw() -> void:
	var unit := minf(size.x, size.y)
	var centre := Vector2(size.x / 2, size.y * 0.42)
	var width := maxf(6.0, unit * 0.045)
	var dim := colour if angles != null else Color(colour, 0.35)
	var shoulder := unit * SHOULDER
	draw_circle(centre + Vector2(0, -unit * 0.15), unit * 0.07, dim)
	draw_line(centre + Vector2(-shoulder, 0), centre + Vector2(shoulder, 0), dim, width, true)
	draw_line(centre, centre + Vector2(0, unit * 0.36), dim, width, true)
	for side in [0, 1]:
		var start := centre + Vector2(shoulder * (-1 if side == 0 else 1), 0)
		var joints := _arm(side, unit)
		draw_polyline(PackedVector2Array([start, start + joints[0], start + joints[1]]), dim, width, true)
		draw_circle(start + joints[1], width * 0.9, dim)


## Elbow and wrist offsets (screen pixels) of one arm; a hanging arm when the angles are unknown.
func _arm(side: int, unit: float) -> Array:
	var shown = angles if angles != null else guide
	var t: Array = [0.0, 0.0, 0.0, 0.0] if shown == null else shown[side]
	var mirror := 1.0 if side == 0 else -1.0  # the right arm: θ3, θ4 mirrored into the left's range
	var upper_rot := Basis(Vector3(0, 0, 1), -t[2] * mirror) * Basis(Vector3(1, 0, 0), -t[1])
	var fore_rot := upper_rot * Basis(Vector3(0, 1, 0), -t[0]) * Basis(Vector3(1, 0, 0), -t[3] * mirror)
	var elbow := _screen(upper_rot * DOWN, side) * unit * UPPER
	return [elbow, elbow + _screen(fore_rot * DOWN, side) * unit * FORE]


static func _screen(v: Vector3, side: int) -> Vector2:
	# Left arm: the model's −x is outwards (screen left); the right arm reflects x.
	return Vector2(v.x if side == 0 else -v.x, -v.y)


static func _valid(value) -> bool:
	if not value is Array or value.size() != 2:
		return false
	for arm in value:
		if not arm is Array or arm.size() != 4:
			return false
		for a in arm:
			if not (a is float and is_finite(a)):
				return false
	return true

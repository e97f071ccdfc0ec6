extends Control
## A player's upper body as the server sees it, drawn from the snapshot's arm angles
## (docs/estimation.md: per arm θ1..θ4; left arm R = Rz(−θ3)·Rx(−θ2)·Ry(−θ1)·Rx(−θ4) acting on
## "down"; the right arm is its mirror image), or before the T-pose calibration gives angles, from
## the snapshot's 2D keypoints. Mirrored like a looking-glass: the player's left arm is on the
## screen's left.

const UPPER := 0.21
const FORE := 0.19
const SHOULDER := 0.1
const DOWN := Vector3(0, -1, 0)
const T_POSE := [[0.0, 0.0, PI / 2, 0.0], [0.0, 0.0, -PI / 2, 0.0]]
## COCO-17 bones of the upper body (shoulders 5/6, elbows 7/8, wrists 9/10, hips 11/12).
const BONES := [[5, 6], [5, 7], [7, 9], [6, 8], [8, 10], [5, 11], [6, 12], [11, 12]]

var angles = null
var keypoints = null
var colour := Color.WHITE
## Drawn faintly while the server has no angles: null (arms hanging) or a pose to show, e.g. T_POSE.
var guide = null


## A snapshot's player: its angles when the server has them, else its 2D skeleton.
func show_player(player: Dictionary, new_colour: Color) -> void:
	var seen = player.get("keypoints")
	keypoints = seen if _valid_keypoints(seen) else null
	show_angles(player.get("angles"), new_colour)


func show_angles(new_angles, new_colour: Color) -> void:
	angles = new_angles if _valid(new_angles) else null
	colour = new_colour
	queue_redraw()


func _draw() -> void:
	var unit := minf(size.x, size.y)
	var centre := Vector2(size.x / 2, size.y * 0.42)
	var width := maxf(6.0, unit * 0.045)
	if angles == null and keypoints != null:
		_draw_keypoints(unit, centre, width)
		return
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


## The 2D skeleton, scaled so that the shoulders span the figure's shoulders, centred on them.
func _draw_keypoints(unit: float, centre: Vector2, width: float) -> void:
	var left: Array = keypoints[5]
	var right: Array = keypoints[6]
	var mid := Vector2((left[0] + right[0]) / 2.0, (left[1] + right[1]) / 2.0)
	var factor := unit * 2.0 * SHOULDER / maxf(absf(left[0] - right[0]), 1.0)
	for bone in BONES:
		var a = keypoints[bone[0]]
		var b = keypoints[bone[1]]
		if a != null and b != null:
			draw_line(_place(a, mid, factor, centre), _place(b, mid, factor, centre), colour, width, true)
	if keypoints[0] != null:  # the nose: the head
		draw_circle(_place(keypoints[0], mid, factor, centre), unit * 0.07, colour)
	for joint in [9, 10]:
		if keypoints[joint] != null:
			draw_circle(_place(keypoints[joint], mid, factor, centre), width * 0.9, colour)


static func _place(point: Array, mid: Vector2, factor: float, centre: Vector2) -> Vector2:
	# The camera sees the player's left on the picture's right: mirror x for the looking-glass view.
	return centre + Vector2(mid.x - point[0], point[1] - mid.y) * factor


## Elbow and wrist offsets (screen pixels) of one arm; a hanging arm when the angles are unknown.
func _arm(side: int, unit: float) -> Array:
	var shown = angles if angles != null else guide
	var t: Array = [0.0, 0.0, 0.0, 0.0] if shown == null else shown[side]
	var limbs := limb_directions(t, side)
	var elbow := _screen(limbs[0], side) * unit * UPPER
	return [elbow, elbow + _screen(limbs[1], side) * unit * FORE]


## The upper arm's and the forearm's unit directions of one arm's angles θ1..θ4 (y up, +z forward,
## x as the left arm's model: −x outwards); also the pose pictograms' (pose_pictogram.gd).
static func limb_directions(t: Array, side: int) -> Array:
	var mirror := 1.0 if side == 0 else -1.0  # the right arm: θ3, θ4 mirrored into the left's range
	var upper_rot := Basis(Vector3(0, 0, 1), -t[2] * mirror) * Basis(Vector3(1, 0, 0), -t[1])
	var fore_rot := upper_rot * Basis(Vector3(0, 1, 0), -t[0]) * Basis(Vector3(1, 0, 0), -t[3] * mirror)
	return [upper_rot * DOWN, fore_rot * DOWN]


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


static func _valid_keypoints(value) -> bool:
	if not value is Array or value.size() != 17 or value[5] == null or value[6] == null:
		return false
	for point in value:
		if point != null and not (point is Array and point.size() == 3):
			return false
	return true

extends RefCounted
## A small stick figure of a pose the player is asked to make, so that a player who cannot read
## the pose's name sees what to do (the rhythm lanes and their gates). Drawn from the pose's held
## arm angles through the skeleton's arm model (skeleton.gd), like a looking-glass: the player's
## left arm on the left. A pose whose arms point mostly forward, towards the viewer, would look
## armless from the front, so it is drawn from the side, facing right, where its arms show at
## full length.

const Skeleton := preload("res://scripts/skeleton.gd")
## The held posture (middle keyframe) of each calisthenics pose's template, θ1..θ4 per arm
## (server/estimation/templates/*.json; tests/unit/test_pose_pictogram.py checks they agree).
const HELD := {
	"left_up": [[0.0, 0.0, 2.6, 0.05], [0.0, 0.0, -0.1, -0.05]],
	"arms_side": [[0.0, 0.0, 1.5, 0.05], [0.0, 0.0, -1.5, -0.05]],
	"arms_up": [[0.0, 0.0, 2.6, 0.05], [0.0, 0.0, -2.6, -0.05]],
	"arms_forward": [[0.0, 1.45, 0.1, 0.05], [0.0, 1.45, -0.1, -0.05]],
	"right_up": [[0.0, 0.0, 0.1, 0.05], [0.0, 0.0, -2.6, -0.05]],
}
const UPPER := 0.24  # limb and body lengths as shares of the figure's height
const FORE := 0.22
const SHOULDER := 0.13
const HEAD := 0.1
const TORSO := 0.42


## "front" or "side": the view in which the pose's arms show longest; "" for a pose without a figure.
static func view_of(pose) -> String:
	if not HELD.has(pose):
		return ""
	var front := 0.0
	var side := 0.0
	for arm in [0, 1]:
		for limb in Skeleton.limb_directions(HELD[pose][arm], arm):
			front += Vector2(limb.x, limb.y).length()
			side += Vector2(limb.z, limb.y).length()
	return "side" if side > front else "front"


## Draws the pose's figure fitted into a `size` × `size` square centred on `centre`; returns its
## view ("" for a pose without a figure: nothing drawn).
static func draw(canvas: CanvasItem, centre: Vector2, size: float, pose, colour: Color) -> String:
	var view := view_of(pose)
	if view == "":
		return ""
	# the figure in units of its height, the neck at the origin: head, shoulders, torso, both arms
	var shoulder := SHOULDER if view == "front" else 0.0
	var lines := [[Vector2(-shoulder, 0), Vector2(shoulder, 0)], [Vector2.ZERO, Vector2(0, TORSO)]]
	for arm in [0, 1]:
		var limbs := Skeleton.limb_directions(HELD[pose][arm], arm)
		var start := Vector2(shoulder * (-1 if arm == 0 else 1), 0)
		var elbow := start + _project(limbs[0], arm, view) * UPPER
		lines.append([start, elbow, elbow + _project(limbs[1], arm, view) * FORE])
	var head := Vector2(0, -HEAD * 1.4)
	var bounds := Rect2(head - Vector2(HEAD, HEAD), Vector2(2 * HEAD, 2 * HEAD))
	for line in lines:
		for point in line:
			bounds = bounds.expand(point)
	var width := maxf(3.0, size * 0.06)
	var scale := (size - 2 * width) / maxf(bounds.size.x, bounds.size.y)
	var offset := centre - bounds.get_center() * scale
	canvas.draw_circle(offset + head * scale, HEAD * scale, colour)
	for line in lines:
		var points := PackedVector2Array()
		for point in line:
			points.append(offset + point * scale)
		canvas.draw_polyline(points, colour, width, true)
	for arm in [2, 3]:  # the hands
		canvas.draw_circle(offset + lines[arm][2] * scale, width * 0.9, colour)
	return view


static func _project(v: Vector3, arm: int, view: String) -> Vector2:
	if view == "side":
		return Vector2(v.z, -v.y)  # facing right: forward is the screen's right
	return Vector2(v.x if arm == 0 else -v.x, -v.y)  # the right arm's model x is mirrored

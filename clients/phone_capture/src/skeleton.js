// Drawing what is seen on the preview: the phone's own keypoints (on-phone mode), or the arms the
// server estimated, drawn from its joint angles (docs/estimation.md: the left arm is
// Rz(-θ3)·Rx(-θ2)·Ry(-θ1)·Rx(-θ4) acting on "down"; the right arm is its mirror image).

const BONES = [[5, 6], [5, 7], [7, 9], [6, 8], [8, 10], [5, 11], [6, 12], [11, 12], [0, 5], [0, 6]];
const MIN_CONFIDENCE = 0.3;

function usable(p) {
  return p && Number.isFinite(p[0]) && Number.isFinite(p[1]) && (p[2] ?? 1) >= MIN_CONFIDENCE;
}

function style(ctx, scale) {
  ctx.lineWidth = Math.max(3, 6 * scale);
  ctx.lineCap = "round";
  ctx.strokeStyle = "#ffd500";
  ctx.fillStyle = "#00e5ff";
}

/** COCO-17 keypoints in picture pixels, drawn scaled by `scale` into `ctx`. */
export function drawKeypoints(ctx, keypoints, scale) {
  style(ctx, scale);
  let drawn = false;
  for (const [a, b] of BONES) {
    const p = keypoints[a];
    const q = keypoints[b];
    if (!usable(p) || !usable(q)) continue;
    ctx.beginPath();
    ctx.moveTo(p[0] * scale, p[1] * scale);
    ctx.lineTo(q[0] * scale, q[1] * scale);
    ctx.stroke();
    drawn = true;
  }
  for (const p of keypoints) {
    if (!usable(p)) continue;
    ctx.beginPath();
    ctx.arc(p[0] * scale, p[1] * scale, Math.max(4, 7 * scale), 0, 2 * Math.PI);
    ctx.fill();
  }
  return drawn;
}

const rx = (a, [x, y, z]) => [x, Math.cos(a) * y - Math.sin(a) * z, Math.sin(a) * y + Math.cos(a) * z];
const ry = (a, [x, y, z]) => [Math.cos(a) * x + Math.sin(a) * z, y, -Math.sin(a) * x + Math.cos(a) * z];
const rz = (a, [x, y, z]) => [Math.cos(a) * x - Math.sin(a) * y, Math.sin(a) * x + Math.cos(a) * y, z];

/** Elbow and wrist of a left arm of unit segments, in the body frame (x, y up, z). */
export function leftArm([t1, t2, t3, t4]) {
  const down = [0, -1, 0];
  const upper = (v) => rz(-t3, rx(-t2, ry(-t1, v)));
  const elbow = upper(down);
  const fore = upper(rx(-t4, down));
  return [elbow, [elbow[0] + fore[0], elbow[1] + fore[1], elbow[2] + fore[2]]];
}

/** A front-view figure of the estimated arms (angles [[left θ1..θ4], [right θ1..θ4]]). */
export function drawArms(ctx, angles, cx, cy, size) {
  if (!angles || angles.flat().some((a) => a === null)) return false;
  style(ctx, size / 120);
  const half = size * 0.35;
  const arm = size * 0.45;
  ctx.beginPath();
  ctx.moveTo(cx - half, cy);
  ctx.lineTo(cx + half, cy);
  ctx.moveTo(cx, cy);
  ctx.lineTo(cx, cy + size);
  ctx.stroke();
  ctx.beginPath();
  ctx.arc(cx, cy - size * 0.3, size * 0.18, 0, 2 * Math.PI);
  ctx.stroke();
  const [left, right] = angles;
  // The player faces the phone: their left arm is on the picture's right.
  const sides = [[leftArm(left), -1, cx + half], [leftArm([right[0], right[1], -right[2], -right[3]]), 1, cx - half]];
  for (const [[elbow, wrist], mirror, sx] of sides) {
    ctx.beginPath();
    ctx.moveTo(sx, cy);
    ctx.lineTo(sx + mirror * elbow[0] * arm, cy - elbow[1] * arm);
    ctx.lineTo(sx + mirror * wrist[0] * arm, cy - wrist[1] * arm);
    ctx.stroke();
  }
  return true;
}

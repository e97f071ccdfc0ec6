// Drawing what is seen on the preview: the phone's own keypoints (on-phone mode), or the 2D
// skeleton the server saw in the last picture it estimated (the `keypoints` of its feedback,
// docs/protocol.md), from the first frame on — before the T-pose calibration gives angles.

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

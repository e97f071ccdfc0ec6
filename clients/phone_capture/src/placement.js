// Where the player should move so that the camera sees the whole upper body. From the phone's own
// keypoints when it has them, otherwise from the server's feedback (status and problem code).
// The answer is a key of the translation catalogues' "placement" section.

const UPPER_BODY = [0, 5, 6, 7, 8, 9, 10, 11, 12]; // nose, shoulders, elbows, wrists, hips
const MARGIN = 0.03;

function seen(p) {
  return p && Number.isFinite(p[0]) && Number.isFinite(p[1]) && (p[2] ?? 1) >= 0.3;
}

export function adviceFromKeypoints(keypoints, width, height) {
  if (!keypoints || !seen(keypoints[5]) || !seen(keypoints[6])) return "no_person";
  const inside = (p) => p[0] > MARGIN * width && p[0] < (1 - MARGIN) * width
    && p[1] > MARGIN * height && p[1] < (1 - MARGIN) * height;
  if (UPPER_BODY.some((i) => !seen(keypoints[i]) || !inside(keypoints[i]))) return "step_back";
  const shoulders = Math.abs(keypoints[5][0] - keypoints[6][0]);
  if (shoulders < 0.08 * width) return "come_closer";
  return "good";
}

export function adviceFromFeedback(feedback) {
  if (!feedback) return "waiting";
  if (feedback.status === "no_person") return "no_person";
  if (feedback.status === "bad_input") return "waiting";
  if (feedback.problem === "arm_joints_missing") return "step_back";
  if (facesAway(feedback)) return "face_the_phone";
  return "good";
}

// The server reads the player's facing after repairing the pose model's front/back flips, which
// the phone's own keypoints still contain: a back to the phone is taken from its feedback.
export function facesAway(feedback) {
  return Boolean(feedback && feedback.problem === "facing_away");
}

export function faceThePhone(advice, feedback) {
  return advice === "good" && facesAway(feedback) ? "face_the_phone" : advice;
}

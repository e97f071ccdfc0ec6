// The pose model on the phone: MediaPipe's web pose solution (npm @mediapipe/pose, the same
// BlazePose model the server runs), its files served by our server under /capture/app/mediapipe/.
// Gives COCO-17 [x, y, confidence] in pixels of the picture, as the server's detector does, and
// the model's own 3D world landmarks (metres, hip-centred) for the stream's optional `world` field.

const BASE = "/capture/app/mediapipe/";
// BlazePose's 33 landmarks -> COCO-17 (nose, eyes, ears, shoulders, elbows, wrists, hips, knees, ankles).
const COCO_FROM_BLAZEPOSE = [0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28];

function loadScript(src) {
  return new Promise((resolve, reject) => {
    const script = document.createElement("script");
    script.src = src;
    script.onload = resolve;
    script.onerror = () => reject(new Error(`could not load ${src}`));
    document.head.appendChild(script);
  });
}

export function cocoKeypoints(landmarks, width, height) {
  return COCO_FROM_BLAZEPOSE.map((i) => {
    const p = landmarks[i];
    return [p.x * width, p.y * height, p.visibility ?? 0];
  });
}

/** COCO-17 [x, y, z] in metres, origin at the hip midpoint (MediaPipe's world landmarks: x right,
 * y down, z away from the camera), or null. */
export function cocoWorld(world) {
  if (!world || world.length < 33) return null;
  const hip = ["x", "y", "z"].map((k) => (world[23][k] + world[24][k]) / 2);
  return COCO_FROM_BLAZEPOSE.map((i) => ["x", "y", "z"].map((k, j) => world[i][k] - hip[j]));
}

export class PoseOnPhone {
  static async load() {
    if (!window.Pose) await loadScript(`${BASE}pose.js`);
    const model = new window.Pose({ locateFile: (file) => BASE + file });
    model.setOptions({ modelComplexity: 0, smoothLandmarks: true, enableSegmentation: false,
      minDetectionConfidence: 0.5, minTrackingConfidence: 0.5 });
    const pose = new PoseOnPhone(model);
    await model.initialize();
    return pose;
  }

  constructor(model) {
    this.model = model;
    this.pending = null;
    this.queue = Promise.resolve();
    model.onResults((results) => {
      const done = this.pending;
      this.pending = null;
      if (done) done(results.poseLandmarks ? results : null);
    });
  }

  /** COCO-17 keypoints of the person in `canvas`, or null when there is nobody. */
  async detect(canvas) {
    const person = await this.detectPerson(canvas);
    return person ? person.keypoints : null;
  }

  /** { keypoints, world } of the person in `canvas` (world null when the model gave none), or
   * null. One detection at a time (the model answers through a single callback): callers queue. */
  detectPerson(canvas) {
    const run = () => new Promise((resolve, reject) => {
      this.pending = resolve;
      this.model.send({ image: canvas }).catch(reject);
    }).then((results) => (results ? {
      keypoints: cocoKeypoints(results.poseLandmarks, canvas.width, canvas.height),
      world: cocoWorld(results.poseWorldLandmarks),
    } : null));
    const result = this.queue.then(run, run);
    this.queue = result.catch(() => null);
    return result;
  }

  close() {
    this.model.close();
  }
}

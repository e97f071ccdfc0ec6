// The picture the phone works on: the camera image cropped to a fixed size (so that pixels mean
// the same thing for the whole session: the server measures the body in them during the T-pose).

export function pictureSize(video, longSide) {
  const w = video.videoWidth || 640;
  const h = video.videoHeight || 480;
  const scale = Math.min(1, longSide / Math.max(w, h));
  return { width: 2 * Math.round((w * scale) / 2), height: 2 * Math.round((h * scale) / 2) };
}

/** Draw `video` to fill a w x h area of `ctx`, cropping what does not fit (like CSS cover). */
export function drawCover(ctx, video, w, h) {
  const vw = video.videoWidth;
  const vh = video.videoHeight;
  if (!vw || !vh) return false;
  const scale = Math.max(w / vw, h / vh);
  const sw = w / scale;
  const sh = h / scale;
  ctx.drawImage(video, (vw - sw) / 2, (vh - sh) / 2, sw, sh, 0, 0, w, h);
  return true;
}

export class Picture {
  constructor(video, width, height) {
    this.video = video;
    this.width = width;
    this.height = height;
    this.canvas = document.createElement("canvas");
    this.canvas.width = width;
    this.canvas.height = height;
    this.ctx = this.canvas.getContext("2d", { willReadFrequently: false });
  }

  grab() {
    return drawCover(this.ctx, this.video, this.width, this.height);
  }

  jpeg(quality) {
    return new Promise((resolve, reject) => {
      this.canvas.toBlob((blob) => (blob ? blob.arrayBuffer().then(resolve, reject)
        : reject(new Error("JPEG encoding failed"))), "image/jpeg", quality);
    });
  }
}

/** Milliseconds to grab and encode one picture of `longSide` pixels (to choose the size). */
export async function encodeCost(video, longSide, tries = 3) {
  const { width, height } = pictureSize(video, longSide);
  const picture = new Picture(video, width, height);
  const start = performance.now();
  for (let i = 0; i < tries; i++) {
    picture.grab();
    await picture.jpeg(0.7);
  }
  return (performance.now() - start) / tries;
}

/** The last few pictures sent to the server, by frame number: the server's skeleton for frame N
 * (its feedback) is drawn on picture N, not on the live camera that has moved on since. */
export class SentPictures {
  constructor(width, height, keep = 4) {
    this.slots = Array.from({ length: keep }, () => {
      const canvas = document.createElement("canvas");
      canvas.width = width;
      canvas.height = height;
      return { frame: null, canvas };
    });
    this.next = 0;
  }

  /** Keep a copy of `source` (the picture just grabbed) as frame `frame`. */
  keep(frame, source) {
    const slot = this.slots[this.next];
    this.next = (this.next + 1) % this.slots.length;
    slot.frame = frame;
    slot.canvas.getContext("2d").drawImage(source, 0, 0);
  }

  /** Picture `frame`, or null when it is gone (or was never sent from this page). */
  get(frame) {
    const slot = this.slots.find((s) => s.frame === frame);
    return slot ? slot.canvas : null;
  }
}

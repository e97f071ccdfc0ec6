// Sends what the camera sees, paced by the server: one message in flight, the next one as soon as
// it is acknowledged (at most MAX_FPS a second). The rate so follows the server, the network and
// the phone on its own; camera pictures also lower their JPEG quality when the round trip is long.

import { PROTOCOL_VERSION } from "./protocol.js";

const MAX_FPS = 15;
const ACK_TIMEOUT_MS = 4000;
const encoder = new TextEncoder();

/** A binary camera-picture message: u32 big-endian header length, JSON header, JPEG bytes. */
export function frameMessage(header, jpeg) {
  const head = encoder.encode(JSON.stringify(header));
  const out = new Uint8Array(4 + head.length + jpeg.byteLength);
  new DataView(out.buffer).setUint32(0, head.length, false);
  out.set(head, 4);
  out.set(new Uint8Array(jpeg), 4 + head.length);
  return out.buffer;
}

export class PacedSender {
  /** produce(ref, frame, t) -> Promise<message | null>; a null skips this turn. */
  constructor(link, cameraId, clock, produce) {
    this.link = link;
    this.cameraId = cameraId;
    this.clock = clock;
    this.produce = produce;
    this.running = false;
    this.inFlight = null;
    this.rttMs = 150;
    this.produceMs = 0;
    this.acks = [];
    this.timer = null;
  }

  start() {
    if (this.running) return;
    this.running = true;
    this.#schedule(0);
  }

  stop() {
    this.running = false;
    if (this.timer !== null) clearTimeout(this.timer);
    this.timer = null;
    this.inFlight = null;
  }

  /** Acknowledgements a second over the last five seconds. */
  get rate() {
    const now = performance.now();
    this.acks = this.acks.filter((at) => now - at < 5000);
    return this.acks.length / 5;
  }

  /** The server answered one of our messages (an `ack`, or an `error` naming it). */
  answered(ref) {
    if (!this.inFlight || this.inFlight.ref !== ref) return;
    const now = performance.now();
    this.rttMs = 0.8 * this.rttMs + 0.2 * (now - this.inFlight.sentAt);
    this.acks.push(now);
    const wait = Math.max(0, 1000 / MAX_FPS - (now - this.inFlight.sentAt));
    this.inFlight = null;
    this.#schedule(wait);
  }

  #schedule(delay) {
    if (this.timer !== null) clearTimeout(this.timer);
    this.timer = setTimeout(() => {
      this.timer = null;
      this.#turn();
    }, delay);
  }

  async #turn() {
    if (!this.running) return;
    if (this.inFlight && performance.now() - this.inFlight.sentAt > ACK_TIMEOUT_MS) this.inFlight = null;
    if (this.inFlight || !this.link.open || this.link.buffered > 0) {
      this.#schedule(50);
      return;
    }
    const frame = this.clock.nextFrame();
    const ref = `${this.cameraId}-${frame}`;
    const started = performance.now();
    let message = null;
    try {
      message = await this.produce(ref, frame, this.clock.now());
    } catch (err) {
      console.warn("capture failed", err);
    }
    this.produceMs = 0.8 * this.produceMs + 0.2 * (performance.now() - started);
    if (!this.running) return;
    if (message !== null && this.link.send(message)) {
      this.inFlight = { ref, sentAt: performance.now() };
      this.#schedule(ACK_TIMEOUT_MS + 10);
    } else {
      this.#schedule(100);
    }
  }
}

/** Camera pictures for the server's detector; quality follows the round trip. `grabbed(frame,
 * canvas)` sees each picture as it is taken (the preview keeps it for the server's answer). */
export function framesProducer(picture, cameraId, sender, grabbed = () => {}) {
  return async (ref, frame, t) => {
    if (!picture.grab()) return null;
    grabbed(frame, picture.canvas);
    const quality = sender().rttMs > 400 ? 0.5 : sender().rttMs > 200 ? 0.65 : 0.8;
    const jpeg = await picture.jpeg(quality);
    return frameMessage({ type: "frame", v: PROTOCOL_VERSION, id: ref, camera: cameraId, t, frame, format: "jpeg" },
      jpeg);
  };
}

/** Keypoints from the pose model on the phone: no picture leaves it. `seen(keypoints, picture)`
 * gets each result with a copy of the picture it was found in (the preview shows them together). */
export function keypointsProducer(picture, cameraId, pose, seen) {
  const shown = document.createElement("canvas");
  shown.width = picture.width;
  shown.height = picture.height;
  return async (ref, frame, t) => {
    if (!picture.grab()) return null;
    shown.getContext("2d").drawImage(picture.canvas, 0, 0);
    const person = await pose.detectPerson(picture.canvas);
    const keypoints = person ? person.keypoints : null;
    seen(keypoints, shown);
    const people = !person ? [] : person.world ? [{ id: 0, keypoints, world: person.world }]
      : [{ id: 0, keypoints }];
    return { type: "keypoints", v: PROTOCOL_VERSION, id: ref, camera: cameraId, t, frame, people };
  };
}

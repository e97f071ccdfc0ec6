// One phone's session after `welcome`: sends what the camera sees (camera pictures or on-phone
// keypoints), draws the preview with the skeleton, guides placement and the T-pose calibration,
// keeps the screen awake, and stops everything when it ends.
import { t } from "./i18n.js";
import { adviceFromFeedback, adviceFromKeypoints, faceThePhone, facesAway } from "./placement.js";
import { drawCover, SentPictures } from "./picture.js";
import { PoseOnPhone } from "./pose_on_phone.js";
import { PROTOCOL_VERSION } from "./protocol.js";
import { framesProducer, keypointsProducer, PacedSender } from "./sender.js";
import { SlowWatch } from "./slowness.js";
import { drawKeypoints } from "./skeleton.js";

const PLACED_FOR_MS = 2000; // placement good this long -> on to the T-pose
const DEVICE_FAST_MS = 120; // on-phone detection at least ~8 a second -> the phone does it
const DEVICE_TOO_SLOW_MS = 300;
const FEEDBACK_STALE_MS = 3000; // no newer feedback this long: back to the live camera, no skeleton

export class CaptureSession {
  /** ui: {preview, seenBy, phaseTitle, phaseText, progress, progressBar, tpose, notice, modeName,
   *  modeWhy, next, switchMode}; hooks: {onFinished(reason), reopenCamera(facing), ensureCamera()} */
  constructor({ link, welcome, picture, video, clock, facing, forcedMode, ui, hooks }) {
    Object.assign(this, { link, welcome, picture, video, clock, facing, ui, hooks });
    this.cameraId = welcome.camera;
    this.serverReadsPictures = true;
    this.pose = null;
    this.posePromise = null;
    this.mode = null;
    this.modeWhy = null;
    this.feedback = null;
    this.feedbackAt = 0;
    this.sent = new SentPictures(picture.width, picture.height);
    this.keypoints = null;
    this.phase = welcome.resumed ? "ready" : "placement";
    this.placedSince = null;
    this.calibration = null;
    this.slow = new SlowWatch();
    this.slowShown = false;
    this.wakeLock = null;
    this.stopped = false;
    this.sender = null;
    this.#setMode(forcedMode === "device" ? "device" : "frames", forcedMode ? "chosen" : "checking");
    if (!forcedMode) this.#tryOnPhone();
    this.frameLoop = requestAnimationFrame(() => this.#draw());
    this.healthTimer = setInterval(() => this.#checkHealth(), 1000);
    this.keepAwake();
    this.render();
  }

  // ---- modes -------------------------------------------------------------------------------
  /** The on-phone model, loaded once (the automatic trial and a switch may ask at once). */
  #loadPose() {
    this.posePromise ??= PoseOnPhone.load().then((pose) => {
      this.pose = pose;
      if (this.stopped) pose.close();
      return pose;
    });
    return this.posePromise;
  }

  async #setMode(mode, why) {
    this.mode = mode;
    this.modeWhy = why;
    if (this.sender) this.sender.stop();
    this.sender = null;
    this.keypoints = null;
    this.shown = null;
    this.render();
    let producer;
    if (mode === "device") {
      try {
        const pose = await this.#loadPose();
        producer = keypointsProducer(this.picture, this.cameraId, pose, (kp, shown) => {
          this.keypoints = kp;
          this.shown = shown;
        });
      } catch (err) {
        console.warn("on-phone pose detection failed", err);
        if (this.serverReadsPictures) {
          this.#setMode("frames", "device_unavailable");
        } else {
          this.finish("no_way_to_see");
        }
        return;
      }
    } else {
      producer = framesProducer(this.picture, this.cameraId, () => this.sender,
        (frame, canvas) => this.sent.keep(frame, canvas));
    }
    if (this.stopped || this.mode !== mode) return;
    this.sender = new PacedSender(this.link, this.cameraId, this.clock, producer);
    if (document.visibilityState === "visible") this.sender.start();
  }

  /** Automatic choice: keep pictures unless the phone itself finds the body fast enough. */
  async #tryOnPhone() {
    let pose;
    try {
      pose = await this.#loadPose();
    } catch {
      if (this.mode === "frames" && this.modeWhy === "checking") this.#setMode("frames", "device_unavailable");
      return;
    }
    if (this.stopped || this.modeWhy !== "checking") return;
    const started = performance.now();
    const tries = 5;
    for (let i = 0; i < tries; i++) {
      this.picture.grab();
      await pose.detect(this.picture.canvas);
    }
    if (this.stopped || this.modeWhy !== "checking") return;
    const each = (performance.now() - started) / tries;
    if (each <= DEVICE_FAST_MS) this.#setMode("device", "phone_fast");
    else this.#setMode("frames", "phone_slow");
  }

  switchMode() {
    this.#setMode(this.mode === "device" ? "frames" : "device", "chosen");
  }

  // ---- messages from the server ------------------------------------------------------------
  onMessage(msg) {
    if (msg.type === "ack") {
      if (this.sender) this.sender.answered(msg.ref);
    } else if (msg.type === "feedback") {
      this.feedback = msg;
      this.feedbackAt = performance.now();
      if (msg.status === "tracking") this.phase = "ready";
      else if (msg.status === "calibrating" && this.phase === "ready") this.phase = "calibration"; // resumed mid-T
      this.render();
    } else if (msg.type === "calibration") {
      this.calibration = msg;
      if (msg.prompt === "done") this.phase = "ready";
      else if (this.phase === "ready") this.phase = "calibration";
      this.render();
    } else if (msg.type === "error") {
      if (this.sender && msg.ref) this.sender.answered(msg.ref);
      if (msg.code === "detector_unavailable") {
        this.serverReadsPictures = false;
        if (this.mode === "frames") this.#setMode("device", "server_cannot");
      }
    }
  }

  onLink(state) {
    this.linkState = state;
    if (state === "online") { // back after the grace period: a new place, a new T-pose
      this.phase = "placement";
      this.calibration = null;
      this.placedSince = null;
    }
    document.body.dataset.link = state;
    this.render();
  }

  // ---- the player's steps ------------------------------------------------------------------
  advice() {
    if (this.mode === "device" && this.keypoints !== undefined && this.sender) {
      return faceThePhone(adviceFromKeypoints(this.keypoints, this.picture.width, this.picture.height), this.feedback);
    }
    return adviceFromFeedback(this.feedback);
  }

  next() {
    if (this.phase === "placement") {
      this.phase = "calibration";
    } else if (this.phase === "calibration") {
      this.link.send({ type: "recalibrate", v: PROTOCOL_VERSION });
      this.calibration = null;
    } else {
      this.finish("finished");
      return;
    }
    this.render();
  }

  async switchCamera() {
    this.facing = this.facing === "user" ? "environment" : "user";
    if (this.sender) this.sender.stop();
    await this.hooks.reopenCamera(this.facing);
    // Another camera sees the body at another size: measure it again.
    this.link.send({ type: "recalibrate", v: PROTOCOL_VERSION });
    this.calibration = null;
    this.phase = "placement";
    this.placedSince = null;
    if (this.sender && document.visibilityState === "visible") this.sender.start();
    this.render();
  }

  #checkHealth() {
    if (this.stopped || !this.sender) return;
    const now = performance.now();
    if (this.phase === "placement") {
      if (this.advice() === "good") {
        this.placedSince ??= now;
        if (now - this.placedSince >= PLACED_FOR_MS) this.phase = "calibration";
      } else {
        this.placedSince = null;
      }
    }
    if (this.mode === "device" && this.modeWhy !== "chosen" && this.serverReadsPictures
        && this.sender.produceMs > DEVICE_TOO_SLOW_MS) {
      this.#setMode("frames", "phone_slow");
    }
    this.slowShown = this.slow.check(now, this.sender, this.link.open);
    this.render();
  }

  // ---- screen ------------------------------------------------------------------------------
  render() {
    const ui = this.ui;
    document.body.dataset.phase = this.phase;
    document.body.dataset.mode = this.mode;
    document.body.dataset.why = this.modeWhy;
    document.body.dataset.status = this.feedback ? this.feedback.status : "";
    const advice = this.advice();
    ui.progress.hidden = this.phase !== "calibration";
    ui.tpose.toggleAttribute("hidden", this.phase !== "calibration"); // an SVG element: no .hidden
    if (this.phase === "placement") {
      ui.phaseTitle.textContent = t("placement.title");
      ui.phaseText.textContent = t(`placement.${advice}`);
      ui.next.textContent = t("placement.next");
    } else if (this.phase === "calibration") {
      const progress = this.calibration ? this.calibration.progress : 0;
      ui.phaseTitle.textContent = t("calibration.title");
      ui.phaseText.textContent = advice === "good" ? t("calibration.t_pose") : t(`placement.${advice}`);
      ui.progressBar.style.width = `${Math.round(100 * progress)}%`;
      ui.progress.setAttribute("aria-valuenow", String(Math.round(100 * progress)));
      ui.next.textContent = t("calibration.again");
    } else {
      ui.phaseTitle.textContent = t("ready.title");
      const done = this.feedback && this.feedback.repetitions;
      ui.phaseText.textContent = (this.feedback && this.feedback.status === "no_person"
        ? t("placement.no_person") : t(facesAway(this.feedback) ? "placement.face_the_phone" : "ready.text"))
        + (done ? ` ${t("result.count", { n: done, match: Math.round(this.feedback.match ?? 0) })}` : "");
      ui.next.textContent = t("ready.finish");
    }
    ui.modeName.textContent = t(`mode.${this.mode}`);
    ui.modeWhy.textContent = t(`mode.why.${this.modeWhy}`);
    ui.switchMode.textContent = t(this.mode === "device" ? "mode.use_frames" : "mode.use_device");
    ui.seenBy.textContent = t(this.mode === "device" ? "preview.seen_by_phone" : "preview.seen_by_server");
    const notice = this.linkState === "reconnecting" ? t("notice.reconnecting")
      : this.slowShown ? t("notice.slow") : "";
    ui.notice.textContent = notice;
    ui.notice.hidden = !notice;
  }

  #draw() {
    if (this.stopped) return;
    const canvas = this.ui.preview;
    const ctx = canvas.getContext("2d");
    const width = canvas.width;
    const height = Math.round((width * this.picture.height) / this.picture.width);
    if (canvas.height !== height) canvas.height = height;
    canvas.classList.toggle("mirror", this.facing === "user");
    // On-phone mode shows the picture the keypoints were found in (a slow phone finds them late);
    // pictures mode the picture the server's last feedback is about, with its skeleton (the live
    // camera, without a skeleton, when that picture is gone or the feedback is old).
    let drawn = false;
    let shownFrame = "live";
    let skeletonFrame = "";
    if (this.mode === "device") {
      if (this.shown) ctx.drawImage(this.shown, 0, 0, width, height);
      else drawCover(ctx, this.video, width, height);
      if (this.keypoints) drawn = drawKeypoints(ctx, this.keypoints, width / this.picture.width);
    } else {
      const fb = this.feedback;
      const sent = fb && performance.now() - this.feedbackAt < FEEDBACK_STALE_MS ? this.sent.get(fb.frame) : null;
      if (sent) {
        ctx.drawImage(sent, 0, 0, width, height);
        shownFrame = String(fb.frame);
        if (fb.keypoints) drawn = drawKeypoints(ctx, fb.keypoints, width / this.picture.width);
        if (drawn) skeletonFrame = String(fb.frame);
      } else {
        drawCover(ctx, this.video, width, height);
      }
    }
    canvas.dataset.pictureFrame = shownFrame; // read by the end-to-end tests: the skeleton belongs
    canvas.dataset.skeletonFrame = skeletonFrame; // to the picture shown
    this.ui.seenBy.hidden = !drawn;
    this.frameLoop = requestAnimationFrame(() => this.#draw());
  }

  // ---- life cycle --------------------------------------------------------------------------
  async keepAwake() {
    if (this.stopped || !("wakeLock" in navigator) || document.visibilityState !== "visible") return;
    try {
      const lock = await navigator.wakeLock.request("screen");
      if (this.stopped) {
        lock.release();
        return;
      }
      this.wakeLock = lock;
      document.body.dataset.awake = "yes"; // the screen stays on (the browser drops it when hidden)
      lock.addEventListener("release", () => { delete document.body.dataset.awake; });
    } catch (err) {
      console.warn("the screen may go dark:", err);
    }
  }

  /** The page became visible again (phone woke up, app switched back). */
  async resume() {
    if (this.stopped) return;
    await this.hooks.ensureCamera(this.facing);
    this.link.nudge();
    this.keepAwake();
    if (this.sender) this.sender.start();
  }

  pause() {
    if (this.sender) this.sender.stop();
  }

  /** End of this phone's session (finished, ended by staff, lost...): camera off at once. */
  finish(reason) {
    if (this.stopped) return;
    this.stopped = true;
    if (this.sender) this.sender.stop();
    cancelAnimationFrame(this.frameLoop);
    clearInterval(this.healthTimer);
    if (this.wakeLock) this.wakeLock.release().catch(() => {});
    if (this.pose) this.pose.close();
    if (reason === "finished") this.link.leave();
    else this.link.close();
    this.hooks.onFinished(reason);
  }
}

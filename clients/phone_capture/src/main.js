// The phone capture page: join with a code, turn the camera on, then hand over to CaptureSession.
// One screen at a time, one big button per screen; every problem gets a kind sentence and a way on.
import { cameraLive, CameraProblem, openCamera, stopCamera } from "./camera.js";
import { CaptureSession } from "./capture_session.js";
import { switchLanguage, t, translatePage } from "./i18n.js";
import { CaptureLink, captureUrl, JoinRefused } from "./link.js";
import { encodeCost, Picture, pictureSize } from "./picture.js";

const STORE = "taiso.capture"; // {code, cameraId, token, epoch}: a reload resumes the place
const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const video = $("camera");
const state = { code: "", cameraId: "main", facing: params.get("camera") === "rear" ? "environment" : "user",
  session: null, screen: "join", problem: null };

// ---- screens ---------------------------------------------------------------------------------
function show(screen) {
  state.screen = screen;
  document.body.dataset.screen = screen;
  for (const section of document.querySelectorAll("[data-screen]")) section.hidden = section.dataset.screen !== screen;
}

function joinMessage(key) {
  const el = $("join-message");
  el.textContent = key ? t(key) : "";
  el.hidden = !key;
}

/** A problem screen: its title and sentence, and one button that leads on. */
function showProblem(key, action) {
  state.problem = { key, action };
  $("problem-title").textContent = t(`problem.${key}.title`);
  $("problem-text").textContent = t(`problem.${key}.text`);
  $("problem-action").textContent = t(`action.${action}`);
  document.body.dataset.problem = key;
  show("problem");
}

function retranslate() {
  translatePage();
  if (state.problem && state.screen === "problem") showProblem(state.problem.key, state.problem.action);
  if (state.session) state.session.render();
  if (state.player) $("player").textContent = state.player();
}

// ---- stored place (so that a reload gets the same place back) --------------------------------
function stored() {
  try {
    return JSON.parse(sessionStorage.getItem(STORE) || "null");
  } catch {
    return null;
  }
}

function clock(epoch) {
  let frame = 0;
  return { epoch, now: () => (Date.now() - epoch) / 1000, nextFrame: () => frame++ };
}

// ---- steps -----------------------------------------------------------------------------------
function askForCode(messageKey = null) {
  stopCamera(video);
  state.cameraId = "main";
  $("code").value = state.code;
  joinMessage(messageKey);
  show("join");
  $("code").focus();
}

function submitCode(event) {
  event.preventDefault();
  const code = $("code").value.replace(/\D/g, "");
  if (code.length !== 6) {
    joinMessage("join.need_six");
    return;
  }
  state.code = code;
  show("permission");
}

async function startCamera() {
  try {
    await openCamera(video, state.facing);
  } catch (err) {
    const reason = err instanceof CameraProblem ? err.reason : "failed";
    showProblem(`camera_${reason}`, reason === "no_camera" || reason === "insecure" ? "new_code" : "retry_camera");
    return false;
  }
  return true;
}

/** The picture size for the session: as large as this phone encodes quickly. */
async function choosePicture() {
  const forced = Number(params.get("size"));
  let longSide = forced > 0 ? forced : 640;
  if (!(forced > 0)) {
    const ms = await encodeCost(video, 640);
    longSide = ms < 30 ? 640 : ms < 70 ? 480 : 320;
  }
  const { width, height } = pictureSize(video, longSide);
  return new Picture(video, width, height);
}

async function join() {
  if (!(await startCamera())) return;
  const picture = await choosePicture();
  const place = stored();
  const resume = place && place.code === state.code && place.cameraId === state.cameraId ? place : null;
  const link = new CaptureLink(captureUrl(location), {
    onMessage: (msg) => state.session && state.session.onMessage(msg),
    onState: (linkState) => {
      if (linkState === "lost") state.session && state.session.finish("lost");
      else if (state.session) state.session.onLink(linkState);
    },
    onEnd: (code) => state.session && state.session.finish(code),
  });
  let welcome;
  try {
    welcome = await link.join(state.code, { id: state.cameraId, width: picture.width, height: picture.height },
      resume ? resume.token : null);
  } catch (err) {
    refused(err instanceof JoinRefused ? err : new JoinRefused("unreachable", String(err)));
    return;
  }
  const epoch = resume ? resume.epoch : Date.now();
  sessionStorage.setItem(STORE, JSON.stringify({ code: state.code, cameraId: state.cameraId,
    token: welcome.resume_token, epoch }));
  state.player = () => t(welcome.camera === "main" ? "camera.player" : "camera.second_player",
    { name: welcome.participant });
  $("player").textContent = state.player();
  show("camera");
  state.session = new CaptureSession({
    link, welcome, picture, video, clock: clock(epoch), facing: state.facing, forcedMode: params.get("mode"),
    ui: { preview: $("preview"), seenBy: $("seen-by"), phaseTitle: $("phase-title"), phaseText: $("phase-text"),
      progress: $("progress"), progressBar: $("progress-bar"), tpose: $("tpose"), notice: $("notice"),
      modeName: $("mode-name"), modeWhy: $("mode-why"), next: $("next"), switchMode: $("switch-mode") },
    hooks: {
      onFinished: finished,
      reopenCamera: async (facing) => {
        stopCamera(video);
        state.facing = facing;
        await startCamera();
      },
      ensureCamera: async () => {
        if (!cameraLive(video)) await startCamera();
      },
    },
  });
}

function refused(err) {
  stopCamera(video);
  switch (err.code) {
    case "join_code_unknown":
    case "join_code_expired":
    case "wrong_player":
    case "too_many_attempts":
      askForCode(`error.${err.code}`);
      break;
    case "slot_taken":
      if (state.cameraId === "main") show("second");
      else showProblem("cameras_taken", "new_code");
      break;
    case "session_ended":
      sessionStorage.removeItem(STORE);
      showProblem("session_ended", "new_code");
      break;
    case "protocol_version":
      showProblem("update", "reload");
      break;
    case "unreachable":
      showProblem("unreachable", "retry");
      break;
    case "database_unavailable":
      showProblem("server_busy", "retry");
      break;
    default:
      showProblem("refused", "retry");
  }
}

function finished(reason) {
  stopCamera(video);
  state.session = null;
  if (["finished", "session_ended", "game_failed"].includes(reason)) sessionStorage.removeItem(STORE);
  const problems = { finished: ["finished", "new_code"], session_ended: ["session_ended", "new_code"],
    replaced: ["replaced", "new_code"], lost: ["lost", "retry"], left: ["left", "retry"], no_way_to_see: ["no_way_to_see", "new_code"],
    game_failed: ["game_failed", "new_code"], too_many_messages: ["too_many_messages", "retry"] };
  const [key, action] = problems[reason] || ["refused", "retry"];
  showProblem(key, action);
}

function problemAction() {
  const action = state.problem ? state.problem.action : "retry";
  state.problem = null;
  delete document.body.dataset.problem;
  if (action === "new_code") {
    state.code = "";
    askForCode();
  } else if (action === "reload") {
    location.reload();
  } else {
    join(); // retry, retry_camera: the same code again
  }
}

// ---- wiring ----------------------------------------------------------------------------------
function main() {
  translatePage();
  $("language").addEventListener("click", () => {
    switchLanguage();
    retranslate();
  });
  $("join-form").addEventListener("submit", submitCode);
  $("code").addEventListener("input", (e) => { e.target.value = e.target.value.replace(/\D/g, "").slice(0, 6); });
  $("camera-on").addEventListener("click", join);
  $("as-second").addEventListener("click", () => {
    state.cameraId = "second";
    join();
  });
  for (const el of document.querySelectorAll("[data-action=new-code]")) el.addEventListener("click", () => askForCode());
  $("problem-action").addEventListener("click", problemAction);
  $("next").addEventListener("click", () => state.session && state.session.next());
  $("switch-camera").addEventListener("click", () => state.session && state.session.switchCamera());
  $("switch-mode").addEventListener("click", () => state.session && state.session.switchMode());
  document.addEventListener("visibilitychange", () => {
    if (!state.session) return;
    if (document.visibilityState === "visible") state.session.resume();
    else state.session.pause();
  });
  window.addEventListener("online", () => state.session && state.session.link.nudge());
  // Leaving the page: the camera goes off now; the place is kept for the grace period (a reload
  // within it gets it back).
  window.addEventListener("pagehide", () => {
    if (state.session) state.session.finish("left");
    stopCamera(video);
  });
  if (!window.isSecureContext) {
    showProblem("camera_insecure", "reload");
    return;
  }
  state.code = (params.get("code") || "").replace(/\D/g, "").slice(0, 6);
  if (state.code.length === 6) show("permission");
  else askForCode();
}

main();

// The phone's camera: open the front or rear one, explain failures with a stable reason, stop it.

export class CameraProblem extends Error {
  constructor(reason, detail) {
    super(detail || reason);
    this.reason = reason; // insecure | denied | no_camera | busy | failed
  }
}

function reasonFor(err) {
  switch (err && err.name) {
    case "NotAllowedError":
    case "SecurityError":
      return "denied";
    case "NotFoundError":
    case "OverconstrainedError":
      return "no_camera";
    case "NotReadableError":
    case "AbortError":
      return "busy";
    default:
      return "failed";
  }
}

/** A playing <video> of the camera facing `facing` ("user" = front, "environment" = rear). */
export async function openCamera(video, facing) {
  if (!window.isSecureContext || !navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
    throw new CameraProblem(window.isSecureContext ? "no_camera" : "insecure");
  }
  let stream;
  try {
    stream = await navigator.mediaDevices.getUserMedia({
      audio: false,
      video: { facingMode: { ideal: facing }, width: { ideal: 1280 }, height: { ideal: 720 } },
    });
  } catch (err) {
    throw new CameraProblem(reasonFor(err), String(err));
  }
  video.srcObject = stream;
  video.muted = true;
  video.playsInline = true;
  await video.play();
  if (!video.videoWidth) {
    await new Promise((resolve) => video.addEventListener("loadedmetadata", resolve, { once: true }));
  }
  return stream;
}

export function stopCamera(video) {
  const stream = video.srcObject;
  if (stream) for (const track of stream.getTracks()) track.stop();
  video.srcObject = null;
}

export function cameraLive(video) {
  const stream = video.srcObject;
  return Boolean(stream) && stream.getVideoTracks().some((t) => t.readyState === "live");
}

// Live status of a running session's phones and players, from the display WebSocket
// (docs/protocol.md): the page subscribes with the display token it got in its URL fragment at
// creation (kept in sessionStorage for reloads of this tab). Texts come from the page (translated).
// An ES module: the protocol's constants are generated (server/protocol/codegen.py).
import { CloseCode, PROTOCOL_VERSION } from "./protocol.js";

(() => {
  const config = JSON.parse(document.getElementById("live-config").textContent);
  const T = config.texts;
  const status = document.getElementById("live-status");
  const key = `taiso-display-${config.session}`;
  const fromHash = new URLSearchParams(location.hash.slice(1)).get("display");
  if (fromHash) {
    sessionStorage.setItem(key, fromHash);
    history.replaceState(null, "", location.pathname + location.search);
  }
  const token = sessionStorage.getItem(key);
  const say = (text) => { status.textContent = text; };
  if (!config.open) { say(T.closed); return; }
  if (!token) { say(T.no_token); return; }
  document.getElementById("display-token").textContent = token;

  const frames = new Map(); // slot -> [[ms, frame number], ...] over the last 3 s
  const rate = (slot, frame) => {
    const now = performance.now();
    const seen = (frames.get(slot) || []).filter(([ms]) => now - ms < 3000);
    if (frame !== undefined && (!seen.length || seen[seen.length - 1][1] !== frame)) seen.push([now, frame]);
    frames.set(slot, seen);
    if (seen.length < 2) return 0;
    const [first, last] = [seen[0], seen[seen.length - 1]];
    return ((last[1] - first[1]) * 1000) / Math.max(1, now - first[0]);
  };
  const show = (player) => {
    const box = document.querySelector(`dl.live[data-slot="${player.slot}"]`);
    if (!box) return;
    box.dataset.connected = String(player.connected);
    box.dataset.status = player.status;
    box.querySelector(".phone").textContent = player.connected ? T.connected : T.away;
    const parts = [T[`status.${player.status}`] || player.status];
    if (player.calibration_progress >= 1) parts.push(T.calibrated);
    if (player.pose) parts.push(`${T.in_pose}: ${player.pose}`);
    box.querySelector(".state").textContent = parts.join(" · ");
    const fps = rate(player.slot, player.last_frame ? player.last_frame.frame : undefined);
    box.querySelector(".rate").textContent = player.connected ? T.fps.replace("{n}", fps.toFixed(0)) : T.none;
    const modes = (player.cameras || []).filter((c) => c.connected && c.mode)
      .map((c) => (c.primary ? "" : `${T.second_camera}: `) + T[`mode.${c.mode}`]);
    box.querySelector(".mode").textContent = modes.length ? modes.join(" · ") : T.none;
  };
  const open = () => {
    const ws = new WebSocket(config.url);
    ws.onopen = () => ws.send(JSON.stringify({ type: "subscribe", v: PROTOCOL_VERSION, session: config.session, token }));
    ws.onmessage = (e) => {
      let msg;
      try {
        msg = JSON.parse(e.data);
      } catch (err) {
        console.warn("taiso: dropped a server message that is not JSON:", String(err));
        return;
      }
      if (msg === null || typeof msg !== "object") return;
      if (msg.type === "subscribed") say(T.live);
      if (msg.type === "snapshot" && Array.isArray(msg.players)) msg.players.forEach(show);
      if (msg.type === "error") say(msg.message);
    };
    ws.onclose = (e) => {
      if (e.code === CloseCode.SESSION_ENDED) { say(T.closed); return; }
      say(T.connecting);
      setTimeout(open, 2000);
    };
  };
  open();
})();

// The phone's WebSocket to the server's /ws/capture (docs/protocol.md): join, send, and get the
// place back after a drop. While the session goes on, a closed socket is reopened with the
// resume token (backing off 0.5 s, 1 s, 2 s, ...) until the server's grace period is over.

import { CloseCode, ErrorCode, PROTOCOL_VERSION } from "./protocol.js";

// Close codes after which trying again cannot help (docs/protocol.md, "Close codes").
const FINAL_CLOSES = new Set([CloseCode.NORMAL, CloseCode.PROTOCOL_VERSION, CloseCode.NOT_JOINED,
  CloseCode.AUTH_FAILED, CloseCode.TOO_MANY_MESSAGES, CloseCode.SLOT_TAKEN, CloseCode.REPLACED,
  CloseCode.SESSION_ENDED, CloseCode.TOO_MANY_ATTEMPTS]);
// The browser's own code for a connection that dropped without a close frame (RFC 6455, 7.1.5).
const ABNORMAL_CLOSE = 1006;
// Why the server ended a joined phone's session, by close code (and the fatal error before it).
function endReason(closeCode, refusal) {
  if (closeCode === CloseCode.SESSION_ENDED) {
    return refusal && refusal.code === ErrorCode.GAME_FAILED ? ErrorCode.GAME_FAILED : ErrorCode.SESSION_ENDED;
  }
  if (closeCode === CloseCode.REPLACED) return ErrorCode.REPLACED;
  if (closeCode === CloseCode.TOO_MANY_MESSAGES) return ErrorCode.TOO_MANY_MESSAGES;
  return refusal ? refusal.code : "closed";
}

/** A server message as an object with a `type`, or null (reported on the console) when it is not
 * one: a malformed message from a proxy or a newer server is dropped, never thrown. */
export function parseServerMessage(text) {
  let msg;
  try {
    msg = JSON.parse(text);
  } catch (err) {
    console.warn("taiso: dropped a server message that is not JSON:", String(err), text.slice(0, 80));
    return null;
  }
  if (msg === null || typeof msg !== "object" || Array.isArray(msg) || typeof msg.type !== "string") {
    console.warn("taiso: dropped a server message without a type:", text.slice(0, 80));
    return null;
  }
  return msg;
}

export class JoinRefused extends Error {
  constructor(code, message, closeCode) {
    super(message || code);
    this.code = code; // a server error code, or "unreachable"
    this.closeCode = closeCode;
  }
}

export function captureUrl(location) {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${location.host}/ws/capture`;
}

export class CaptureLink {
  /** events: onMessage(msg), onState("online"|"reconnecting"|"resumed"|"lost"), onEnd(code) */
  constructor(url, events) {
    this.url = url;
    this.events = events;
    this.ws = null;
    this.welcome = null;
    this.joinMessage = null;
    this.stopped = false;
    this.retry = null;
    this.deadline = 0;
  }

  get open() {
    return this.ws !== null && this.ws.readyState === WebSocket.OPEN && this.welcome !== null;
  }

  get buffered() {
    return this.ws ? this.ws.bufferedAmount : 0;
  }

  /** Join with a code and camera; resolves with the `welcome`, rejects with JoinRefused. */
  join(code, camera, resumeToken = null) {
    this.joinMessage = { type: "join", v: PROTOCOL_VERSION, id: "join", code, camera };
    if (resumeToken) this.joinMessage.resume_token = resumeToken;
    return this.#connect();
  }

  #connect() {
    return new Promise((resolve, reject) => {
      let ws;
      try {
        ws = new WebSocket(this.url);
      } catch (err) {
        reject(new JoinRefused("unreachable", String(err)));
        return;
      }
      ws.binaryType = "arraybuffer";
      this.ws = ws;
      let welcomed = false;
      let refusal = null;
      ws.onopen = () => ws.send(JSON.stringify(this.joinMessage));
      ws.onmessage = (event) => {
        if (typeof event.data !== "string") return;
        const msg = parseServerMessage(event.data);
        if (msg === null) return; // reported and dropped: one bad message never ends the link
        if (!welcomed) {
          if (msg.type === "welcome") {
            welcomed = true;
            this.welcome = msg;
            this.joinMessage.resume_token = msg.resume_token;
            resolve(msg);
          } else if (msg.type === "error") {
            refusal = msg;
          }
          return;
        }
        if (msg.type === "error" && msg.fatal) refusal = msg; // the reason for the close that follows
        this.events.onMessage(msg);
      };
      ws.onclose = (event) => {
        if (this.ws === ws) this.ws = null;
        if (!welcomed) {
          reject(new JoinRefused(refusal ? refusal.code : "unreachable",
            refusal ? refusal.message : "", event.code));
          return;
        }
        this.#closed(event.code, refusal);
      };
    });
  }

  #closed(closeCode, refusal) {
    if (this.stopped) return;
    if (FINAL_CLOSES.has(closeCode)) {
      this.stopped = true;
      this.events.onEnd(endReason(closeCode, refusal));
      return;
    }
    this.deadline = Date.now() + 1000 * (this.welcome ? this.welcome.grace_s : 30);
    this.#reconnect(500);
  }

  #reconnect(delay) {
    this.events.onState("reconnecting");
    this.retry = setTimeout(async () => {
      this.retry = null;
      if (this.stopped) return;
      try {
        const welcome = await this.#connect();
        this.events.onState(welcome.resumed ? "resumed" : "online");
      } catch (err) {
        if (this.stopped) return;
        if (err.code !== "unreachable" && err.closeCode !== ABNORMAL_CLOSE
          && err.closeCode !== CloseCode.INTERNAL_ERROR) {
          this.stopped = true;
          this.events.onEnd(err.code);
        } else if (Date.now() + delay < this.deadline) {
          this.#reconnect(Math.max(500, Math.min(delay * 2, 4000)));
        } else {
          this.stopped = true;
          this.events.onState("lost");
        }
      }
    }, delay);
  }

  /** Reconnect now (the network came back, the phone woke up) instead of waiting for a timer. */
  nudge() {
    if (this.retry !== null) {
      clearTimeout(this.retry);
      this.retry = null;
      this.#reconnect(0);
    }
  }

  send(msg) {
    if (!this.open) return false;
    this.ws.send(typeof msg === "string" || msg instanceof ArrayBuffer || ArrayBuffer.isView(msg)
      ? msg : JSON.stringify(msg));
    return true;
  }

  /** The player is done: the server scores what is in progress and frees the place. */
  leave() {
    this.send({ type: "leave", v: PROTOCOL_VERSION });
    this.close();
  }

  /** Close without leaving (page hidden for good, or left): the place is kept for the grace period. */
  close() {
    this.stopped = true;
    if (this.retry !== null) clearTimeout(this.retry);
    if (this.ws) this.ws.close(CloseCode.NORMAL);
    this.ws = null;
  }
}

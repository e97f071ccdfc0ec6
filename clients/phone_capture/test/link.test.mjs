// The capture link against malformed server messages (`npm test`, node's own test runner): each
// one is reported and dropped, the join and the session go on. A stand-in WebSocket plays the
// server's side, so the real handlers of link.js run as they do in the browser.
import assert from "node:assert/strict";
import { afterEach, beforeEach, test } from "node:test";

import { CaptureLink, parseServerMessage } from "../src/link.js";
import { CloseCode, PROTOCOL_VERSION } from "../src/protocol.js";

const MALFORMED = ["{not json", "", "null", "42", "\"text\"", "[]", "{\"no\": \"type\"}", "{\"type\": 7}"];

class FakeSocket {
  static OPEN = 1;
  static last = null;
  constructor(url) {
    this.url = url;
    this.readyState = FakeSocket.OPEN;
    this.sent = [];
    this.bufferedAmount = 0;
    FakeSocket.last = this;
    queueMicrotask(() => this.onopen());
  }
  send(data) { this.sent.push(data); }
  close(code) { this.closedWith = code; }
  receive(text) { this.onmessage({ data: text }); }
}

const warnings = [];
const originalWarn = console.warn;
beforeEach(() => {
  globalThis.WebSocket = FakeSocket;
  warnings.length = 0;
  console.warn = (...args) => warnings.push(args.join(" "));
});
afterEach(() => { console.warn = originalWarn; });

const WELCOME = JSON.stringify({ type: "welcome", v: PROTOCOL_VERSION, session: 1, player: 0, participant: "Hana",
  camera: "front", game: "exercise", template: null, resume_token: "t", resumed: false, grace_s: 30,
  max_frame_bytes: 500000 });

test("parseServerMessage returns objects with a type and null for anything else", () => {
  assert.deepEqual(parseServerMessage("{\"type\":\"pong\"}"), { type: "pong" });
  for (const text of MALFORMED) assert.equal(parseServerMessage(text), null, text);
  assert.equal(warnings.length, MALFORMED.length);
});

test("malformed messages before the welcome are dropped and the join still succeeds", async () => {
  const link = new CaptureLink("ws://server/ws/capture", { onMessage() {}, onState() {}, onEnd() {} });
  const joined = link.join("123456", { id: "front", width: 640, height: 480 });
  await new Promise((resolve) => queueMicrotask(resolve));
  const socket = FakeSocket.last;
  assert.equal(JSON.parse(socket.sent[0]).v, PROTOCOL_VERSION);
  for (const text of MALFORMED) assert.doesNotThrow(() => socket.receive(text), text);
  socket.receive(WELCOME);
  const welcome = await joined;
  assert.equal(welcome.participant, "Hana");
  assert.equal(warnings.length, MALFORMED.length);
  link.close();
  assert.equal(socket.closedWith, CloseCode.NORMAL);
});

test("malformed messages after the welcome never reach the session; good ones do", async () => {
  const seen = [];
  const link = new CaptureLink("ws://server/ws/capture", { onMessage: (m) => seen.push(m), onState() {}, onEnd() {} });
  const joined = link.join("123456", { id: "front", width: 640, height: 480 });
  await new Promise((resolve) => queueMicrotask(resolve));
  const socket = FakeSocket.last;
  socket.receive(WELCOME);
  await joined;
  for (const text of MALFORMED) assert.doesNotThrow(() => socket.receive(text), text);
  socket.receive(JSON.stringify({ type: "pong", v: PROTOCOL_VERSION, server_time: 1 }));
  assert.deepEqual(seen.map((m) => m.type), ["pong"]);
  assert.ok(link.open);
  link.close();
});

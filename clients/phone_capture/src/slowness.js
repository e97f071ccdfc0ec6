// When to tell the player that the phone is slow: only after sustained slowness. The first
// seconds of every sender are slow anyway (the pose model loads, the browser compiles, the server
// warms up), so a banner then would only cover the instructions for nothing.

const SLOW_RATE = 2; // fewer answered messages a second than this (over the sender's last 5 s) is slow
const WARM_UP_MS = 8000; // not judged until this long after the sender's first answer...
const MAX_WARM_UP_MS = 20000; // ...or after this long without any answer
const SLOW_FOR_MS = 10000; // slow this long without a break: tell the player

export class SlowWatch {
  constructor() {
    this.sender = null;
  }

  /** Whether the page should say the phone is slow now. `sender` is the PacedSender in use (a new
   * one starts a new warm-up, as does a closed link); `now` in performance.now() milliseconds. */
  check(now, sender, open) {
    if (sender !== this.sender || !open || !sender) {
      this.sender = open ? sender : null;
      this.since = now;
      this.answeredAt = null;
      this.slowSince = null;
      return false;
    }
    const rate = sender.rate;
    if (this.answeredAt === null && rate > 0) this.answeredAt = now;
    const warm = this.answeredAt !== null ? now - this.answeredAt >= WARM_UP_MS : now - this.since >= MAX_WARM_UP_MS;
    if (!warm || rate >= SLOW_RATE) {
      this.slowSince = null;
      return false;
    }
    this.slowSince ??= now;
    return now - this.slowSince >= SLOW_FOR_MS;
  }
}

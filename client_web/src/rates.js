// Rates over a sliding window, for the HUD's link panel: the server's achieved tick rate (ticks per
// server second, from the snapshots' tick and time) and the snapshots received per local second.

export class RateMeter {
  constructor(windowSeconds = 2) {
    this.windowSeconds = windowSeconds;
    this.samples = []; // [count, seconds]
  }

  /** Records that the running count was `count` at time `seconds`. */
  add(count, seconds) {
    const last = this.samples[this.samples.length - 1];
    if (last && (seconds < last[1] || count < last[0])) this.samples.length = 0; // restarted clock or counter
    this.samples.push([count, seconds]);
    while (this.samples.length > 2 && seconds - this.samples[1][1] >= this.windowSeconds) this.samples.shift();
  }

  /** Counts per second over the window, or null until two samples span some time. */
  rate() {
    if (this.samples.length < 2) return null;
    const [c0, t0] = this.samples[0];
    const [c1, t1] = this.samples[this.samples.length - 1];
    return t1 > t0 ? (c1 - c0) / (t1 - t0) : null;
  }

  clear() {
    this.samples.length = 0;
  }
}

// The client never simulates: it draws the server's poses about two snapshot intervals in the past,
// interpolating between the two snapshots around that moment. Two intervals of delay hide one late
// or lost snapshot without a visible stall (docs/architecture.md, "The numbers").

/**
 * Snapshots ordered by server time, each `{time, poses}` with `time` in server seconds and `poses`
 * an array of Float32Arrays (one per wrestler, equal lengths from snapshot to snapshot).
 */
export class SnapshotBuffer {
  constructor({ capacity = 64 } = {}) {
    this.capacity = capacity;
    this.items = [];
    this.output = null; // reused Float32Arrays: sample() allocates nothing per frame
  }

  get latest() {
    return this.items.length ? this.items[this.items.length - 1] : null;
  }

  get size() {
    return this.items.length;
  }

  clear() {
    this.items.length = 0;
  }

  /** Adds a snapshot; one not newer than the latest (duplicated or reordered) is dropped. */
  push(snapshot) {
    const latest = this.latest;
    if (latest && snapshot.time <= latest.time) return false;
    this.items.push(snapshot);
    if (this.items.length > this.capacity) this.items.splice(0, this.items.length - this.capacity);
    return true;
  }

  /**
   * Poses at server time `renderTime`: the linear blend of the snapshots just before and after it;
   * before the oldest the oldest, after the newest the newest (held, never extrapolated).
   * Returns `{poses, from, to, alpha}` or null while the buffer is empty. The returned arrays are
   * reused by the next call.
   */
  sample(renderTime) {
    const items = this.items;
    if (!items.length) return null;
    let i = items.length - 1;
    while (i > 0 && items[i - 1].time > renderTime) i -= 1;
    // Now items[i] is the first snapshot later than renderTime (or the oldest/newest at the ends).
    const to = items[i];
    const from = i > 0 ? items[i - 1] : to;
    const alpha = from === to ? 1 : Math.min(1, (renderTime - from.time) / (to.time - from.time));
    const poses = this.ensureOutput(to.poses);
    for (let w = 0; w < poses.length; w += 1) {
      lerpInto(poses[w], from.poses[w], to.poses[w], alpha);
    }
    // Prune what no future sample can need: everything older than the snapshot just before renderTime.
    if (i > 1) items.splice(0, i - 1);
    return { poses, from, to, alpha };
  }

  ensureOutput(shape) {
    const fits = this.output && this.output.length === shape.length &&
      this.output.every((array, w) => array.length === shape[w].length);
    if (!fits) this.output = shape.map((array) => new Float32Array(array.length));
    return this.output;
  }
}

/** out[k] = a[k] + (b[k] − a[k])·t for every element. */
export function lerpInto(out, a, b, t) {
  for (let k = 0; k < out.length; k += 1) out[k] = a[k] + (b[k] - a[k]) * t;
  return out;
}

/**
 * Maps local time (performance.now() ms) to server time (s). Each snapshot gives one sample of
 * server_time − local_arrival, which is the true offset minus that snapshot's network delay; the
 * least-delayed samples are the best, so the estimate rises quickly to a higher sample and sinks only
 * slowly, which keeps render time smooth under jitter.
 */
export class ServerClock {
  constructor({ rise = 0.5, sink = 0.02, snapSeconds = 1.0 } = {}) {
    Object.assign(this, { rise, sink, snapSeconds });
    this.offset = null; // seconds: server time − local time
  }

  get ready() {
    return this.offset !== null;
  }

  reset() {
    this.offset = null;
  }

  observe(serverTime, localMs) {
    const sample = serverTime - localMs / 1000;
    // A jump this large is a new server clock (restart, resumed tab), not jitter: start over.
    if (this.offset === null || Math.abs(sample - this.offset) > this.snapSeconds) {
      this.offset = sample;
      return;
    }
    const gain = sample > this.offset ? this.rise : this.sink;
    this.offset += (sample - this.offset) * gain;
  }

  /** Server time (s) corresponding to local time `localMs`. */
  serverTimeAt(localMs) {
    return localMs / 1000 + (this.offset ?? 0);
  }
}

// Reconnect delays: 100 ms, doubling, capped at 5 s, each with ±20 % jitter so that many clients
// dropped by one network blip do not all knock again in the same millisecond.

export const BACKOFF_FIRST_MS = 100;
export const BACKOFF_MAX_MS = 5000;

export class Backoff {
  /**
   * @param {{firstMs?: number, maxMs?: number, jitter?: number, random?: () => number}} options
   *   `random` is injectable so tests see exact delays.
   */
  constructor({ firstMs = BACKOFF_FIRST_MS, maxMs = BACKOFF_MAX_MS, jitter = 0.2, random = Math.random } = {}) {
    Object.assign(this, { firstMs, maxMs, jitter, random });
    this.attempt = 0;
  }

  /** The delay before the next attempt (ms); each call counts as one more failed attempt. */
  next() {
    const base = Math.min(this.maxMs, this.firstMs * 2 ** this.attempt);
    this.attempt += 1;
    const spread = 1 + this.jitter * (2 * this.random() - 1);
    return Math.min(this.maxMs, Math.round(base * spread));
  }

  /** Back to the first, short delay: call once a connection has really been established. */
  reset() {
    this.attempt = 0;
  }
}

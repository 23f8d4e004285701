// One player's (or spectator's) websocket to a match, kept alive across network trouble: a dropped
// connection is retried with backoff (100 ms → 5 s) and the first message on the new socket resumes
// the seat with its token, so a blip costs nothing but a short pause. Refusals that retrying cannot
// fix (no such match, seat taken, bad token, closed for abuse) end it with the server's reason.
// The reconnecting itself is ReconnectingSocket's (socket.js); this adds the seat, pings and silence.

import { CloseCode, FINAL_CLOSE_CODES } from './close-codes.js';
import { messages } from './protocol.js';
import { ReconnectingSocket } from './socket.js';

export { FINAL_CLOSE_CODES };

/** The application heartbeat (shared/protocol.md §3): a ping every PING_INTERVAL_MS, the link checked
 *  every CHECK_MS. The server answers each ping and sends snapshots 30 times a second, so SILENCE_MS
 *  without a word means the link is dead even if TCP has not noticed: found within ≤ 2 s. */
export const PING_INTERVAL_MS = 500;
export const CHECK_MS = 250;
export const SILENCE_MS = 1500;
/** A new connection still not open after this long (e.g. started while offline) is given up and retried. */
export const CONNECT_TIMEOUT_MS = 3000;

export class Connection extends ReconnectingSocket {
  /**
   * @param {{
   *   url: string,                          the websocket URL
   *   join: object,                         the join message for the first connection
   *   token?: string,                       a seat token kept from earlier: resume instead of joining
   *   onMessage: (message: object) => void, every decoded server message, welcome included
   *   onStatus: (status: {state: 'connecting'|'open'|'retrying'|'closed', delayMs?, attempt?, code?, error?}) => void,
   *   WebSocketImpl?, backoff?, now?: () => number,   injectable for tests
   * }} options
   */
  constructor({ join, token = null, ...options }) {
    super({ ...options, finalCodes: FINAL_CLOSE_CODES });
    this.join = join;
    this.token = token; // a player's seat token (from its welcome): every reconnect resumes with it
    this.welcomed = false;
    this.lastError = null; // the server's last error message, to explain a close
    this.pingId = 0;
    this.pingsInFlight = new Map(); // id → send time (ms)
    this.rttMs = null;
    this.lastHeardMs = 0;
    this.pingTimer = null;
    this.onOnline = () => this.retryNow(); // back online: reconnect now, not when the backoff says
    globalThis.addEventListener?.('online', this.onOnline);
  }

  open() {
    this.welcomed = false;
    super.open();
    const socket = this.socket;
    this.later(CONNECT_TIMEOUT_MS, () => {
      // Only a socket still opening: once open, the welcome (skeleton, catalogue) may take a while to
      // arrive on a slow link or a busy server, and giving up then would never let it through.
      if (socket && this.socket === socket && socket.readyState === 0) this.giveUp(socket, 'connect timeout');
    });
  }

  /** Gives up a socket that went quiet (or never got through), so the reconnect starts now. */
  giveUp(socket, reason) {
    this.closed(socket, CloseCode.ABNORMAL, reason);
    socket?.close(CloseCode.SILENT, 'silent');
  }

  opened() {
    this.lastHeardMs = this.now();
    this.sendNow(this.token ? messages.resume(this.token) : this.join);
  }

  receive(data) {
    this.lastHeardMs = this.now();
    super.receive(data);
  }

  handle(message) {
    if (message.type === 'welcome') {
      this.welcomed = true;
      if (message.token) this.token = message.token;
      this.backoff.reset();
      this.lastError = null;
      this.rttMs = null; // the figure starts afresh: no late pong from before the break counts
      this.startPinging();
      this.onStatus({ state: 'open' });
    } else if (message.type === 'pong') {
      const sent = this.pingsInFlight.get(message.id);
      if (sent !== undefined) {
        this.pingsInFlight.delete(message.id);
        const rtt = this.now() - sent;
        this.rttMs = this.rttMs === null ? rtt : 0.5 * this.rttMs + 0.5 * rtt; // smoothed a little for display
      }
    } else if (message.type === 'error') {
      this.lastError = message;
    }
  }

  disconnected() {
    this.stopPinging();
    this.welcomed = false;
  }

  closing(code, reason) {
    return { state: 'closed', code, reason, error: this.lastError };
  }

  /** Sends a message if the seat is live; intents are never queued across a reconnect (they would be stale). */
  send(message) {
    if (!this.welcomed) return false;
    return this.sendNow(message);
  }

  startPinging() {
    this.stopPinging();
    let lastPing = -Infinity;
    let lastCheck = this.now();
    let waived = false;
    const tick = () => {
      const now = this.now();
      // A check that comes late means this page was frozen or starved (a busy device, a background
      // tab): what arrived meanwhile may still be queued, so that one check does not judge silence —
      // the next one does, late or not (a page always starved must still notice a dead link).
      const late = now - lastCheck > 3 * CHECK_MS;
      lastCheck = now;
      const judge = !late || waived;
      waived = late && !waived;
      if (judge && now - this.lastHeardMs > SILENCE_MS) {
        // Half-open link: give it up ourselves so the reconnect starts now, not minutes later.
        this.giveUp(this.socket, 'silent');
        return;
      }
      if (now - lastPing < PING_INTERVAL_MS - 1) return;
      lastPing = now;
      this.pingId = (this.pingId + 1) % 2 ** 31;
      this.pingsInFlight.set(this.pingId, now);
      if (this.pingsInFlight.size > 8) this.pingsInFlight.delete(this.pingsInFlight.keys().next().value);
      this.sendNow(messages.ping(this.pingId));
    };
    tick();
    this.pingTimer = setInterval(tick, CHECK_MS);
  }

  stopPinging() {
    clearInterval(this.pingTimer);
    this.pingTimer = null;
    this.pingsInFlight.clear();
  }

  /** Leaves on purpose: tells the server (a player's seat is released) and stops reconnecting. */
  leave() {
    if (this.welcomed) this.sendNow(messages.leave());
    this.stop();
  }

  stop() {
    globalThis.removeEventListener?.('online', this.onOnline);
    super.stop();
  }
}

// One player's (or spectator's) websocket to a match, kept alive across network trouble: a dropped
// connection is retried with backoff (100 ms → 5 s) and the first message on the new socket resumes
// the seat with its token, so a blip costs nothing but a short pause. Refusals that retrying cannot
// fix (no such match, seat taken, bad token, closed for abuse) end it with the server's reason.
// The reconnecting itself is ReconnectingSocket's (socket.js); this adds the seat, pings and silence.

import { CloseCode, FINAL_CLOSE_CODES } from './close-codes.js';
import { messages } from './protocol.js';
import { ReconnectingSocket } from './socket.js';

export { FINAL_CLOSE_CODES };

const PING_INTERVAL_MS = 2000;
/** Snapshots come 30 times a second; this much silence means the link is dead even if TCP has not noticed. */
const SILENCE_MS = 6000;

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
  }

  open() {
    this.welcomed = false;
    super.open();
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
      this.startPinging();
      this.onStatus({ state: 'open' });
    } else if (message.type === 'pong') {
      const sent = this.pingsInFlight.get(message.id);
      if (sent !== undefined) {
        this.pingsInFlight.delete(message.id);
        const rtt = this.now() - sent;
        this.rttMs = this.rttMs === null ? rtt : 0.8 * this.rttMs + 0.2 * rtt; // smoothed for display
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
    const tick = () => {
      const now = this.now();
      if (now - this.lastHeardMs > SILENCE_MS) {
        // Half-open link: give it up ourselves so the reconnect starts now, not minutes later.
        const socket = this.socket;
        this.closed(socket, CloseCode.ABNORMAL, 'silent');
        socket?.close(CloseCode.SILENT, 'silent');
        return;
      }
      this.pingId = (this.pingId + 1) % 2 ** 31;
      this.pingsInFlight.set(this.pingId, now);
      if (this.pingsInFlight.size > 8) this.pingsInFlight.delete(this.pingsInFlight.keys().next().value);
      this.sendNow(messages.ping(this.pingId));
    };
    this.pingTimer = setInterval(tick, PING_INTERVAL_MS);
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
}

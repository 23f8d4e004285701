// One player's (or spectator's) websocket to a match, kept alive across network trouble: a dropped
// connection is retried with backoff (100 ms → 5 s) and the first message on the new socket resumes
// the seat with its token, so a blip costs nothing but a short pause. Refusals that retrying cannot
// fix (no such match, seat taken, bad token, closed for abuse) end it with the server's reason.

import { Backoff } from './backoff.js';
import { decodeMessage, encodeMessage, messages, ProtocolError } from './protocol.js';

/** Close codes after which reconnecting cannot help (shared/protocol.md, "Close codes"). */
export const FINAL_CLOSE_CODES = new Set([1000, 1008, 1009, 4001, 4004, 4009, 4010, 4011, 4012]);

const PING_INTERVAL_MS = 2000;
/** Snapshots come 30 times a second; this much silence means the link is dead even if TCP has not noticed. */
const SILENCE_MS = 6000;

export class Connection {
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
  constructor({ url, join, token = null, onMessage, onStatus, WebSocketImpl = globalThis.WebSocket,
    backoff = new Backoff(), now = () => performance.now() }) {
    Object.assign(this, { url, join, onMessage, onStatus, WebSocketImpl, backoff, now });
    this.token = token; // a player's seat token (from its welcome): every reconnect resumes with it
    this.socket = null;
    this.welcomed = false;
    this.stopped = false;
    this.lastError = null; // the server's last error message, to explain a close
    this.pingId = 0;
    this.pingsInFlight = new Map(); // id → send time (ms)
    this.rttMs = null;
    this.lastHeardMs = 0;
    this.timers = new Set();
    this.pingTimer = null;
  }

  /** Opens the first connection. */
  start() {
    this.stopped = false;
    this.open();
  }

  open() {
    this.onStatus({ state: 'connecting', attempt: this.backoff.attempt });
    const socket = new this.WebSocketImpl(this.url);
    socket.binaryType = 'arraybuffer';
    this.socket = socket;
    this.welcomed = false;
    socket.onopen = () => {
      this.lastHeardMs = this.now();
      this.sendNow(this.token ? messages.resume(this.token) : this.join);
    };
    socket.onmessage = (event) => this.receive(event.data);
    socket.onclose = (event) => this.closed(socket, event.code, event.reason);
    socket.onerror = () => {}; // a close event always follows; that is where it is handled
  }

  receive(data) {
    this.lastHeardMs = this.now();
    let message;
    try {
      message = decodeMessage(data);
    } catch (error) {
      if (error instanceof ProtocolError) return console.warn('topowrestle: ignoring a frame:', error.message);
      throw error;
    }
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
    this.onMessage(message);
  }

  closed(socket, code, reason) {
    if (!socket || socket !== this.socket) return; // an old socket we already gave up on
    this.stopPinging();
    this.socket = null;
    this.welcomed = false;
    if (this.stopped) return;
    if (FINAL_CLOSE_CODES.has(code)) {
      this.stopped = true;
      this.onStatus({ state: 'closed', code, reason, error: this.lastError });
      return;
    }
    const delayMs = this.backoff.next();
    this.onStatus({ state: 'retrying', delayMs, attempt: this.backoff.attempt, code });
    this.later(delayMs, () => {
      if (!this.stopped) this.open();
    });
  }

  /** Sends a message if the seat is live; intents are never queued across a reconnect (they would be stale). */
  send(message) {
    if (!this.welcomed) return false;
    return this.sendNow(message);
  }

  sendNow(message) {
    const socket = this.socket;
    if (!socket || socket.readyState !== 1) return false;
    socket.send(encodeMessage(message));
    return true;
  }

  startPinging() {
    this.stopPinging();
    const tick = () => {
      const now = this.now();
      if (now - this.lastHeardMs > SILENCE_MS) {
        // Half-open link: give it up ourselves so the reconnect starts now, not minutes later.
        const socket = this.socket;
        this.closed(socket, 1006, 'silent');
        socket?.close(4999, 'silent');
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

  later(ms, fn) {
    const id = setTimeout(() => {
      this.timers.delete(id);
      fn();
    }, ms);
    this.timers.add(id);
  }

  /** Leaves on purpose: tells the server (a player's seat is released) and stops reconnecting. */
  leave() {
    if (this.welcomed) this.sendNow(messages.leave());
    this.stop();
  }

  /** Stops without a word to the server (the seat stays held for its resume window). */
  stop() {
    this.stopped = true;
    this.stopPinging();
    for (const id of this.timers) clearTimeout(id);
    this.timers.clear();
    const socket = this.socket;
    this.socket = null;
    socket?.close(1000, 'bye');
  }
}

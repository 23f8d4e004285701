// The client's one reconnecting websocket: binary msgpack frames, a dropped connection retried with
// backoff (100 ms → 5 s), close codes after which retrying cannot help ending it for good, and codes
// after which it pauses until started again. The game's Connection (connection.js) and the posture
// editor (editor.js) both run on it; what each says first and makes of a message is theirs.

import { Backoff } from './backoff.js';
import { CloseCode } from './close-codes.js';
import { decodeMessage, encodeMessage, ProtocolError } from './protocol.js';

export class ReconnectingSocket {
  /**
   * @param {{
   *   url: string,                          the websocket URL
   *   onMessage: (message: object) => void, every decoded server message
   *   onStatus: (status: {state: 'connecting'|'open'|'retrying'|'paused'|'closed', delayMs?, attempt?, code?, error?}) => void,
   *   onOpen?: () => void,                  the socket is open: say what comes first
   *   finalCodes?: Set<number>,             close codes that end it for good (status 'closed')
   *   pauseCodes?: Set<number>,             close codes that pause it until `start()` (status 'paused')
   *   WebSocketImpl?, backoff?, now?: () => number,   injectable for tests
   * }} options
   */
  constructor({ url, onMessage, onStatus, onOpen = () => {}, finalCodes = new Set([CloseCode.NORMAL]),
    pauseCodes = new Set(), WebSocketImpl = globalThis.WebSocket, backoff = new Backoff(), now = () => performance.now() }) {
    Object.assign(this, { url, onMessage, onStatus, onOpen, finalCodes, pauseCodes, WebSocketImpl, backoff, now });
    this.socket = null;
    this.stopped = false;
    this.paused = false;
    this.timers = new Set();
  }

  /** Opens the connection (again, after a pause). */
  start() {
    this.stopped = false;
    this.paused = false;
    this.open();
  }

  open() {
    this.onStatus({ state: 'connecting', attempt: this.backoff.attempt });
    const socket = new this.WebSocketImpl(this.url);
    socket.binaryType = 'arraybuffer';
    this.socket = socket;
    socket.onopen = () => this.opened();
    socket.onmessage = (event) => this.receive(event.data);
    socket.onclose = (event) => this.closed(socket, event.code, event.reason);
    socket.onerror = () => {}; // a close event always follows; that is where it is handled
  }

  /** The socket is open (a subclass may say something first instead). */
  opened() {
    this.onOpen();
  }

  receive(data) {
    let message;
    try {
      message = decodeMessage(data);
    } catch (error) {
      if (error instanceof ProtocolError) return console.warn('topowrestle: ignoring a frame:', error.message);
      throw error;
    }
    this.handle(message);
    this.onMessage(message);
  }

  /** A decoded message, before `onMessage` sees it (for subclasses). */
  handle(_message) {}

  /** The socket is gone (for subclasses: stop what ran while it was open). */
  disconnected() {}

  /** What the status says when the connection ended for good (a subclass adds the server's reason). */
  closing(code, reason) {
    return { state: 'closed', code, reason };
  }

  closed(socket, code, reason) {
    if (!socket || socket !== this.socket) return; // an old socket we already gave up on
    this.disconnected();
    this.socket = null;
    if (this.stopped) return;
    if (this.finalCodes.has(code)) {
      this.stopped = true;
      this.onStatus(this.closing(code, reason));
      return;
    }
    if (this.pauseCodes.has(code)) {
      this.paused = true;
      this.onStatus({ state: 'paused', code });
      return;
    }
    const delayMs = this.backoff.next();
    this.onStatus({ state: 'retrying', delayMs, attempt: this.backoff.attempt, code });
    this.later(delayMs, () => {
      if (!this.stopped && !this.paused) this.open();
    });
  }

  /** Retries at once if a retry is pending (the browser is back online): no waiting out the backoff. */
  retryNow() {
    if (this.stopped || this.paused || this.socket) return false;
    for (const id of this.timers) clearTimeout(id);
    this.timers.clear();
    this.open();
    return true;
  }

  /** Sends a message on the open socket; false when there is none. */
  sendNow(message) {
    const socket = this.socket;
    if (!socket || socket.readyState !== 1) return false;
    socket.send(encodeMessage(message));
    return true;
  }

  later(ms, fn) {
    const id = setTimeout(() => {
      this.timers.delete(id);
      fn();
    }, ms);
    this.timers.add(id);
  }

  /** Stops for good, closing normally; no reconnect. */
  stop() {
    this.stopped = true;
    this.disconnected();
    for (const id of this.timers) clearTimeout(id);
    this.timers.clear();
    const socket = this.socket;
    this.socket = null;
    socket?.close(CloseCode.NORMAL, 'bye');
  }
}

// A WebSocket stand-in for the socket tests: records what is sent; the test opens, answers and closes
// it. Each call makes a fresh class with its own list of sockets (no state shared between tests).

import { encode } from '@msgpack/msgpack';
import { decodeMessage } from '../src/protocol.js';

export function fakeSockets() {
  const all = [];
  class FakeSocket {
    constructor(url) {
      this.url = url;
      this.readyState = 0;
      this.sent = [];
      all.push(this);
    }

    send(bytes) { this.sent.push(decodeMessage(bytes)); }

    close(code = 1000) { this.drop(code); }

    open() { this.readyState = 1; this.onopen?.(); }

    receive(message) { this.onmessage?.({ data: encode(message) }); }

    drop(code) {
      if (this.readyState === 3) return;
      this.readyState = 3;
      this.onclose?.({ code, reason: '' });
    }
  }
  return { all, FakeSocket };
}

import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { Backoff } from '../src/backoff.js';
import { CloseCode } from '../src/close-codes.js';
import { ReconnectingSocket } from '../src/socket.js';
import { fakeSockets } from './fake-socket.js';

describe('ReconnectingSocket (the posture editor\'s way)', () => {
  let sockets;
  let statuses;
  let received;
  let opens;
  const make = () => new ReconnectingSocket({
    url: 'ws://test/ws/editor', WebSocketImpl: sockets.FakeSocket, backoff: new Backoff({ jitter: 0 }),
    finalCodes: new Set(), pauseCodes: new Set([CloseCode.IDLE]),
    onOpen: () => { opens += 1; },
    onMessage: (m) => received.push(m), onStatus: (s) => statuses.push(s),
  });

  beforeEach(() => {
    vi.useFakeTimers();
    sockets = fakeSockets();
    statuses = [];
    received = [];
    opens = 0;
  });

  afterEach(() => vi.useRealTimers());

  it('retries after a lost or full server, pauses after an idle close until started again', () => {
    const socket = make();
    socket.start();
    sockets.all[0].open();
    expect(opens).toBe(1);
    expect(socket.sendNow({ type: 'reset' })).toBe(true);
    expect(sockets.all[0].sent).toEqual([{ type: 'reset' }]);
    sockets.all[0].receive({ type: 'editor_frame', seq: 1 });
    expect(received).toEqual([{ type: 'editor_frame', seq: 1 }]);

    sockets.all[0].drop(CloseCode.TRY_AGAIN);
    expect(statuses.at(-1)).toMatchObject({ state: 'retrying', code: CloseCode.TRY_AGAIN, delayMs: 100 });
    vi.advanceTimersByTime(100);
    expect(sockets.all).toHaveLength(2);
    sockets.all[1].open();

    sockets.all[1].drop(CloseCode.IDLE);
    expect(statuses.at(-1)).toEqual({ state: 'paused', code: CloseCode.IDLE });
    expect(socket.paused).toBe(true);
    expect(socket.sendNow({ type: 'reset' })).toBe(false);
    vi.advanceTimersByTime(10_000);
    expect(sockets.all).toHaveLength(2); // paused: no reconnect by itself
    socket.start();
    expect(sockets.all).toHaveLength(3);
    socket.stop();
    expect(sockets.all[2].readyState).toBe(3);
  });
});

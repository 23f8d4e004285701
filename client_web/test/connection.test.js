import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { Backoff } from '../src/backoff.js';
import { CHECK_MS, CONNECT_TIMEOUT_MS, Connection, SILENCE_MS } from '../src/connection.js';
import { fakeSockets } from './fake-socket.js';

const welcome = (token) => ({ type: 'welcome', seat: 0, token });

describe('Connection', () => {
  let sockets;
  let statuses;
  let received;
  const make = (options = {}) => new Connection({
    url: 'ws://test/ws', join: { type: 'join', protocol: 1, match: 'abc' }, WebSocketImpl: sockets.FakeSocket,
    backoff: new Backoff({ jitter: 0 }), onMessage: (m) => received.push(m), onStatus: (s) => statuses.push(s), ...options,
  });

  beforeEach(() => {
    vi.useFakeTimers();
    sockets = fakeSockets();
    statuses = [];
    received = [];
  });

  afterEach(() => vi.useRealTimers());

  it('joins first, then resumes with the token after a drop, waiting 100 ms, 200 ms, …', () => {
    const connection = make();
    connection.start();
    sockets.all[0].open();
    expect(sockets.all[0].sent[0].type).toBe('join');
    sockets.all[0].receive(welcome('T'.repeat(32)));
    expect(statuses.at(-1)).toEqual({ state: 'open' });

    sockets.all[0].drop(1006);
    expect(statuses.at(-1)).toMatchObject({ state: 'retrying', delayMs: 100, attempt: 1 });
    vi.advanceTimersByTime(99);
    expect(sockets.all).toHaveLength(1);
    vi.advanceTimersByTime(1);
    expect(sockets.all).toHaveLength(2);
    sockets.all[1].drop(1006); // the server is still away
    expect(statuses.at(-1)).toMatchObject({ delayMs: 200, attempt: 2 });
    vi.advanceTimersByTime(200);
    sockets.all[2].open();
    expect(sockets.all[2].sent[0]).toEqual({ type: 'resume', protocol: 1, token: 'T'.repeat(32) });
    sockets.all[2].receive(welcome(null));
    expect(connection.backoff.attempt).toBe(0); // a real connection resets the backoff
    expect(connection.token).toBe('T'.repeat(32));
    connection.stop();
  });

  it('gives up on refusals retrying cannot fix, with the server\'s reason', () => {
    make().start();
    sockets.all[0].open();
    sockets.all[0].receive({ type: 'error', code: 'match_full', message: 'both seats are taken' });
    sockets.all[0].drop(4009);
    expect(statuses.at(-1)).toMatchObject({ state: 'closed', code: 4009, error: { code: 'match_full' } });
    vi.advanceTimersByTime(10_000);
    expect(sockets.all).toHaveLength(1);
  });

  it('sends intents only while the seat is live', () => {
    const connection = make();
    connection.start();
    sockets.all[0].open();
    expect(connection.send({ type: 'ready' })).toBe(false); // before welcome
    sockets.all[0].receive(welcome('T'.repeat(32)));
    expect(connection.send({ type: 'ready' })).toBe(true);
    expect(sockets.all[0].sent.at(-1)).toEqual({ type: 'ready' });
    connection.stop();
  });

  it('measures the round trip from ping to pong', () => {
    let now = 1000;
    const connection = make({ now: () => now });
    connection.start();
    sockets.all[0].open();
    sockets.all[0].receive(welcome('T'.repeat(32)));
    vi.advanceTimersByTime(2000);
    const ping = sockets.all[0].sent.find((m) => m.type === 'ping');
    now += 40;
    sockets.all[0].receive({ type: 'pong', id: ping.id, time: 5 });
    expect(connection.rttMs).toBe(40);
    connection.stop();
  });

  it('drops a link that went silent and reconnects on its own', () => {
    let now = 0;
    const connection = make({ now: () => now });
    connection.start();
    sockets.all[0].open();
    sockets.all[0].receive(welcome('T'.repeat(32)));
    now = SILENCE_MS - 100;
    vi.advanceTimersByTime(CHECK_MS);
    expect(statuses.at(-1)).toMatchObject({ state: 'open' }); // not silent for long enough yet
    now = SILENCE_MS + 1; // nothing heard for 1.5 s: found at the next check, so within 2 s
    vi.advanceTimersByTime(CHECK_MS);
    expect(statuses.at(-1)).toMatchObject({ state: 'retrying' });
    vi.advanceTimersByTime(100);
    expect(sockets.all).toHaveLength(2);
    vi.advanceTimersByTime(CONNECT_TIMEOUT_MS - 200);
    expect(sockets.all).toHaveLength(2); // one reconnect, not one per close notice
    vi.advanceTimersByTime(400); // that one never got through: given up and retried
    expect(sockets.all).toHaveLength(3);
    connection.stop();
  });

  it('pings every half second and retries at once when the browser is back online', () => {
    const connection = make();
    connection.start();
    sockets.all[0].open();
    sockets.all[0].receive(welcome('T'.repeat(32)));
    vi.advanceTimersByTime(1000);
    expect(sockets.all[0].sent.filter((m) => m.type === 'ping').length).toBeGreaterThanOrEqual(2);
    sockets.all[0].close(1006);
    expect(statuses.at(-1)).toMatchObject({ state: 'retrying' });
    expect(connection.retryNow()).toBe(true); // what the window's 'online' event does
    expect(sockets.all).toHaveLength(2);
    expect(connection.retryNow()).toBe(false); // a socket is already on its way
    connection.stop();
  });

  it('leaving says so to the server and stops reconnecting', () => {
    const connection = make();
    connection.start();
    sockets.all[0].open();
    sockets.all[0].receive(welcome('T'.repeat(32)));
    connection.leave();
    expect(sockets.all[0].sent.at(-1)).toEqual({ type: 'leave' });
    vi.advanceTimersByTime(10_000);
    expect(sockets.all).toHaveLength(1);
  });
});

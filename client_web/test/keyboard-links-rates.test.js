import { describe, expect, it } from 'vitest';
import { digitOf, walkFromKeys } from '../src/keyboard.js';
import { matchSocketUrl, parseLink, websocketUrl } from '../src/links.js';
import { RateMeter } from '../src/rates.js';
import { canSpectateAfter, closeText } from '../src/texts.js';

describe('walkFromKeys', () => {
  const limits = { speed: 0.8, turnRate: 1.2 };

  it('maps WASD/QE and the arrows to forward, left and turn', () => {
    expect(walkFromKeys(new Set(['KeyW']), limits)).toEqual([0.8, 0, 0]);
    expect(walkFromKeys(new Set(['ArrowDown', 'KeyD']), limits).map((v) => +v.toFixed(4))).toEqual([-0.5657, -0.5657, 0]);
    expect(walkFromKeys(new Set(['KeyQ']), limits)).toEqual([0, 0, 1.2]);
    expect(walkFromKeys(new Set(['ArrowRight']), limits)).toEqual([0, 0, -1.2]);
  });

  it('cancels opposite keys and never exceeds the speed', () => {
    expect(walkFromKeys(new Set(['KeyW', 'KeyS']), limits)).toEqual([0, 0, 0]);
    expect(walkFromKeys(new Set(['KeyW', 'ArrowUp']), limits)).toEqual([0.8, 0, 0]);
  });
});

describe('digitOf', () => {
  it('reads 1–9 from the top row and the keypad only', () => {
    expect(digitOf('Digit3')).toBe(3);
    expect(digitOf('Numpad9')).toBe(9);
    expect(digitOf('Digit0')).toBeNull();
    expect(digitOf('KeyA')).toBeNull();
  });
});

describe('parseLink', () => {
  it('reads the server\'s seat, open and spectator links', () => {
    expect(parseLink('?match=k3J9x0aB2cQd&seat=1')).toEqual({ kind: 'match', matchId: 'k3J9x0aB2cQd', seat: 1, spectate: false });
    expect(parseLink('?match=abc')).toEqual({ kind: 'match', matchId: 'abc', seat: null, spectate: false });
    expect(parseLink('?match=abc&spectate=1')).toEqual({ kind: 'match', matchId: 'abc', seat: null, spectate: true });
    expect(parseLink('')).toEqual({ kind: 'lobby' });
  });

  it('calls out a link that cannot work', () => {
    expect(parseLink('?match=no*way').kind).toBe('bad');
    expect(parseLink('?match=abc&seat=2').reason).toContain('seat');
    expect(parseLink(`?match=${'x'.repeat(33)}`).kind).toBe('bad');
  });
});

describe('websocketUrl', () => {
  it('follows the page: ws beside http, wss beside https', () => {
    expect(websocketUrl('/ws', { protocol: 'http:', host: '127.0.0.1:8000' })).toBe('ws://127.0.0.1:8000/ws');
    expect(websocketUrl('/ws', { protocol: 'https:', host: 'example.org' })).toBe('wss://example.org/ws');
  });
});

describe('matchSocketUrl', () => {
  const page = { protocol: 'http:', host: '127.0.0.1:8000' };
  it("takes the absolute URL a cluster's lookup names (another process), else this page's socket", () => {
    expect(matchSocketUrl('ws://10.0.0.7:8003/ws', '/ws', page)).toBe('ws://10.0.0.7:8003/ws');
    expect(matchSocketUrl('wss://game-3.example.org/ws', '/ws', page)).toBe('wss://game-3.example.org/ws');
    expect(matchSocketUrl('/ws', '/ws', page)).toBe('ws://127.0.0.1:8000/ws');
    expect(matchSocketUrl(undefined, '/ws', page)).toBe('ws://127.0.0.1:8000/ws');
    expect(matchSocketUrl('http://evil.example/ws', '/ws', page)).toBe('ws://127.0.0.1:8000/ws');
  });
});

describe('RateMeter', () => {
  it('gives counts per second over its window and restarts with a reset counter', () => {
    const meter = new RateMeter(2);
    expect(meter.rate()).toBeNull();
    for (let k = 0; k <= 300; k += 1) meter.add(k * 2, k / 30); // 60 ticks per second
    expect(meter.rate()).toBeCloseTo(60);
    meter.add(5, 11); // a new server: tick numbers start again
    meter.add(65, 12);
    expect(meter.rate()).toBeCloseTo(60);
  });
});

describe('closeText', () => {
  it('prefers the server\'s error code and knows the close codes', () => {
    expect(closeText(4009, { code: 'match_full' })).toContain('full');
    expect(closeText(4004, null)).toContain('does not exist');
    expect(closeText(4010)).toContain('expired');
    expect(canSpectateAfter(4009, { code: 'seat_taken' })).toBe(true);
    expect(canSpectateAfter(4004, { code: 'match_not_found' })).toBe(false);
  });
});

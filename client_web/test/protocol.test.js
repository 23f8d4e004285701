import { encode } from '@msgpack/msgpack';
import { describe, expect, it } from 'vitest';
import { decodeMessage, decodeSnapshot, encodeMessage, float32s, messages, PROTOCOL_VERSION, ProtocolError } from '../src/protocol.js';

/** Little-endian float32 bytes of `values`, as the server packs them (numpy '<f4'). */
function le32(values) {
  const view = new DataView(new ArrayBuffer(values.length * 4));
  values.forEach((v, k) => view.setFloat32(4 * k, v, true));
  return new Uint8Array(view.buffer);
}

/** A snapshot frame as the server sends it, with n segments per wrestler. */
function snapshotFrame(n = 20, dof = 42) {
  const segments = Array.from({ length: 2 * n * 6 }, (_, k) => k * 0.5);
  const q = Array.from({ length: 2 * dof }, (_, k) => -k);
  // A one-byte string first puts the bin payloads at odd offsets, as msgpack often does.
  return encode({ type: 'snapshot', a: 'x', tick: 7, time: 12.5, phase: 'free', segments: le32(segments), q: le32(q), moves: ['rear_choke'] });
}

describe('float32s', () => {
  it('reads little-endian floats from a bin at an odd offset by copying them', () => {
    const bytes = le32([1.5, -2.25, 1e-3]);
    const padded = new Uint8Array(bytes.length + 1);
    padded.set(bytes, 1);
    const view = padded.subarray(1); // byteOffset 1: new Float32Array(view.buffer, 1) would throw
    const floats = float32s(view);
    expect(floats).toBeInstanceOf(Float32Array);
    expect(floats.byteOffset).toBe(0);
    expect(Array.from(floats)).toEqual([1.5, -2.25, Math.fround(1e-3)]);
  });

  it('rejects a payload that is not whole floats, or not binary', () => {
    expect(() => float32s(new Uint8Array(5))).toThrow(ProtocolError);
    expect(() => float32s('abcd')).toThrow(ProtocolError);
  });
});

describe('decodeMessage', () => {
  it('decodes a msgpack map with a string type from an ArrayBuffer or a Uint8Array', () => {
    const bytes = encode({ type: 'event', kind: 'lock', seat: 1 });
    expect(decodeMessage(bytes)).toEqual({ type: 'event', kind: 'lock', seat: 1 });
    const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
    expect(decodeMessage(buffer).kind).toBe('lock');
  });

  it('rejects what is not a message', () => {
    expect(() => decodeMessage(encode([1, 2]))).toThrow(ProtocolError);
    expect(() => decodeMessage(encode({ kind: 'no type' }))).toThrow(ProtocolError);
    expect(() => decodeMessage(encode(null))).toThrow(ProtocolError);
    expect(() => decodeMessage(new Uint8Array([0xc1]))).toThrow(ProtocolError); // 0xc1: never used in msgpack
  });
});

describe('decodeSnapshot', () => {
  it('splits the (2, 20, 2, 3) segments and (2, 42) q into per-seat Float32Arrays', () => {
    const snapshot = decodeSnapshot(decodeMessage(snapshotFrame()), 20);
    expect(snapshot.poses).toHaveLength(2);
    expect(snapshot.poses[0]).toHaveLength(120);
    expect(snapshot.poses[1][0]).toBe(60); // element 120 of the whole array, 120 × 0.5
    expect(snapshot.poses[0][5]).toBe(2.5); // segment 0's end z
    expect(snapshot.q[1][0]).toBe(-42);
    expect([snapshot.tick, snapshot.time, snapshot.phase, snapshot.moves]).toEqual([7, 12.5, 'free', ['rear_choke']]);
  });

  it('rejects a pose of the wrong size', () => {
    expect(() => decodeSnapshot(decodeMessage(snapshotFrame(19)), 20)).toThrow(/expected 240/);
  });
});

describe('client messages', () => {
  it('round-trip through msgpack with exactly the documented fields', () => {
    const drag = decodeMessage(encodeMessage(messages.dragStart(1, 13, 0.123456, [0.111119, -2, 1.5])));
    expect(drag).toEqual({ type: 'drag_start', drag: 1, segment: 13, fraction: 0.1235, target: [0.1111, -2, 1.5] });
    expect(messages.join('abc', { seat: 1, name: 'Ana' }))
      .toEqual({ type: 'join', protocol: PROTOCOL_VERSION, match: 'abc', role: 'player', seat: 1, name: 'Ana' });
    expect(messages.resume('t'.repeat(32))).toEqual({ type: 'resume', protocol: 1, token: 't'.repeat(32) });
    expect(messages.walk(0.5, 0, -1)).toEqual({ type: 'walk', forward: 0.5, left: 0, turn: -1 });
    expect(messages.pick('rear_choke')).toEqual({ type: 'pick', move: 'rear_choke' });
    expect(messages.ik(true)).toEqual({ type: 'ik', on: true });
    expect(messages.ping(3)).toEqual({ type: 'ping', id: 3 });
  });

  it('keeps fractions inside [0, 1] after rounding', () => {
    expect(messages.dragStart(0, 0, 1.00004, [0, 0, 0]).fraction).toBe(1);
    expect(messages.dragStart(0, 0, -0.00004, [0, 0, 0]).fraction).toBe(0);
  });
});

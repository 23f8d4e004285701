// The wire format (shared/protocol.md): every frame is one binary msgpack map with a string "type".
// This module only turns bytes into plain objects and back; it knows the message shapes, not the
// game. Poses arrive as little-endian float32 `bin` fields which msgpack places at arbitrary byte
// offsets, so they are copied into fresh (aligned) buffers before becoming Float32Arrays.

import { decode, encode } from '@msgpack/msgpack';

export const PROTOCOL_VERSION = 1;

export class ProtocolError extends Error {}

const LITTLE_ENDIAN_HOST = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;

/** A msgpack `bin` payload (Uint8Array view at any offset) as a new Float32Array of its LE floats. */
export function float32s(bytes) {
  if (!(bytes instanceof Uint8Array)) throw new ProtocolError('expected a binary field of float32s');
  if (bytes.byteLength % 4 !== 0) throw new ProtocolError(`float32 field of ${bytes.byteLength} bytes`);
  const n = bytes.byteLength / 4;
  if (LITTLE_ENDIAN_HOST) return new Float32Array(bytes.slice().buffer, 0, n); // slice(): aligned copy
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  return Float32Array.from({ length: n }, (_, k) => view.getFloat32(4 * k, true));
}

/** A received frame (ArrayBuffer or Uint8Array) as a message object; ProtocolError if it is not one. */
export function decodeMessage(data) {
  let message;
  try {
    message = decode(data instanceof ArrayBuffer ? new Uint8Array(data) : data);
  } catch (error) {
    throw new ProtocolError(`undecodable frame: ${error.message}`);
  }
  if (message === null || typeof message !== 'object' || Array.isArray(message) || typeof message.type !== 'string') {
    throw new ProtocolError('a message is a msgpack map with a string "type"');
  }
  return message;
}

/**
 * A snapshot with its poses unpacked: `poses[seat]` the Float32Array of that wrestler's segments
 * (n_segments × start xyz, end xyz, metres) and `q[seat]` its configuration (dof values), as
 * subarray views of one aligned copy each.
 */
export function decodeSnapshot(message, nSegments) {
  const segments = float32s(message.segments);
  const perWrestler = nSegments * 6;
  if (segments.length !== 2 * perWrestler) {
    throw new ProtocolError(`snapshot has ${segments.length} segment floats, expected ${2 * perWrestler}`);
  }
  const q = message.q instanceof Uint8Array ? float32s(message.q) : new Float32Array(0);
  const dof = q.length / 2;
  return {
    ...message,
    poses: [segments.subarray(0, perWrestler), segments.subarray(perWrestler)],
    q: [q.subarray(0, dof), q.subarray(dof)],
  };
}

/** A message object as one binary frame. */
export function encodeMessage(message) {
  return encode(message);
}

// Client → server messages, one builder each, so field names live in exactly one place.
const round4 = (v) => Math.round(v * 1e4) / 1e4; // 0.1 mm: plenty, and keeps frames small
const vec3 = (v) => [round4(v[0]), round4(v[1]), round4(v[2])];

export const messages = {
  join: (match, { role = 'player', seat = null, name = '' } = {}) =>
    ({ type: 'join', protocol: PROTOCOL_VERSION, match, role, seat, name }),
  resume: (token) => ({ type: 'resume', protocol: PROTOCOL_VERSION, token }),
  dragStart: (drag, segment, fraction, target) =>
    ({ type: 'drag_start', drag, segment, fraction: Math.min(1, Math.max(0, round4(fraction))), target: vec3(target) }),
  dragMove: (drag, target) => ({ type: 'drag_move', drag, target: vec3(target) }),
  dragEnd: (drag) => ({ type: 'drag_end', drag }),
  walk: (forward, left, turn) => ({ type: 'walk', forward, left, turn }),
  pick: (move) => ({ type: 'pick', move }),
  ik: (on) => ({ type: 'ik', on }),
  ready: () => ({ type: 'ready' }),
  rematch: () => ({ type: 'rematch' }),
  leave: () => ({ type: 'leave' }),
  ping: (id) => ({ type: 'ping', id }),
};

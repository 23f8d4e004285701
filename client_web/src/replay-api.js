// The replay HTTP API (shared/protocol.md §11): the history list, one replay, its streamed frames.

import { decodeMultiStream } from '@msgpack/msgpack';
import { ApiError, request } from './api.js';

/** A page of replays, newest first: `{replays: [...], next_before}`; `match` keeps one match's. */
export function listReplays({ limit = 10, before = null, match = null } = {}) {
  const query = new URLSearchParams({ limit: String(limit) });
  if (before !== null) query.set('before', String(before));
  if (match !== null) query.set('match', match);
  return request(`/api/replays?${query}`);
}

/** One replay: summary, rules, events and timeline markers. */
export function getReplay(id) {
  return request(`/api/replays/${encodeURIComponent(id)}`);
}

/** Calls `onFrames(frames)` for each batch of frames as it arrives; resolves with the frame count. */
export async function streamFrames(id, onFrames, { signal } = {}) {
  const response = await fetch(`/api/replays/${encodeURIComponent(id)}/frames`, { signal });
  if (!response.ok || !response.body) throw new ApiError(response.status, 'http_error', `The frames could not be loaded (${response.status}).`);
  let count = 0;
  for await (const message of decodeMultiStream(response.body)) {
    if (message?.type === 'frames') {
      count += message.frames.length;
      onFrames(message.frames);
    }
  }
  return count;
}

/** The move catalogue (for move titles): `[{name, display_name, ...}]`. */
export async function getMoves() {
  return (await request('/api/moves')).moves;
}

// The server's HTTP API (shared/protocol.md §1 and §10): the lobby's matches, the posture editor's
// move library and FSM rebuilds.

export class ApiError extends Error {
  constructor(status, code, message, detail = {}) {
    super(message);
    Object.assign(this, { status, code, detail });
  }
}

/** fetch → the JSON body; an `ApiError` (with the server's code and message) for a refusal or no server. */
export async function request(path, init) {
  let response;
  try {
    response = await fetch(path, { headers: { 'content-type': 'application/json' }, ...init });
  } catch {
    throw new ApiError(0, 'offline', 'The server cannot be reached. Is it running?');
  }
  const body = await response.json().catch(() => ({}));
  if (!response.ok) {
    const detail = body.detail ?? {};
    throw new ApiError(response.status, detail.code ?? 'http_error', detail.message ?? `The server answered ${response.status}.`, detail);
  }
  return body;
}

/** Creates a match; `bot` (a bot kind) puts a server-hosted bot in `botSeat` playing at `botLevel`
 *  (easy | normal | hard; the server's default when null), aiming for `botMove` if given (a move name).
 *  → {id, links, ...} */
export function createMatch({ bot = null, botSeat = 1, botMove = null, botLevel = null } = {}) {
  const body = bot
    ? { bot, bot_seat: botSeat, ...(botMove ? { bot_move: botMove } : {}), ...(botLevel ? { bot_level: botLevel } : {}) }
    : {};
  return request('/api/matches', { method: 'POST', body: JSON.stringify(body) });
}

/** One match's status (in a cluster: from any process, with the `ws` URL of the one running it);
 *  ApiError `match_not_found` (with `detail.reason`: `unknown` | `process_gone`) when there is none. */
export function matchStatus(matchId) {
  return request(`/api/matches/${encodeURIComponent(matchId)}`);
}

/** Matches with a free seat. → [{id, phase, players, spectators, ...}] */
export async function openMatches() {
  return (await request('/api/matches')).matches;
}

/** The skeleton (segments, radii, colours, chains). */
export function getSkeleton() {
  return request('/api/skeleton');
}

/** The editor's chains, slider ranges, move names and latest rebuild job. */
export function getEditorInfo() {
  return request('/api/editor');
}

/** Saves a user move: `{move, replace}` → `{move, offered, rebuild_needed}`; ApiError with the reason. */
export function saveMove(body) {
  return request('/api/editor/moves', { method: 'POST', body: JSON.stringify(body) });
}

/** The user moves saved on this server: `{moves: [move file, ...], offered}`. */
export function userMoves() {
  return request('/api/editor/moves');
}

/** Deletes a user move → `{deleted, offered, rebuild_needed}`; ApiError (`move_not_found`, `builtin_move`). */
export function deleteMove(name) {
  return request(`/api/editor/moves/${encodeURIComponent(name)}`, { method: 'DELETE' });
}

/** Starts the FSM rebuild → `{job}`; ApiError `rebuild_running` (with `detail.job`) while one runs. */
export function startRebuild() {
  return request('/api/editor/rebuild', { method: 'POST', body: '{}' });
}

/** One rebuild job's state → `{job}`. */
export function rebuildJob(id) {
  return request(`/api/editor/rebuild/${encodeURIComponent(id)}`);
}

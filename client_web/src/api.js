// The lobby's HTTP API (shared/protocol.md, "HTTP API"): create a match, list open ones.

export class ApiError extends Error {
  constructor(status, code, message) {
    super(message);
    Object.assign(this, { status, code });
  }
}

async function request(path, init) {
  let response;
  try {
    response = await fetch(path, { headers: { 'content-type': 'application/json' }, ...init });
  } catch {
    throw new ApiError(0, 'offline', 'The server cannot be reached. Is it running?');
  }
  const body = await response.json().catch(() => ({}));
  if (!response.ok) {
    const detail = body.detail ?? {};
    throw new ApiError(response.status, detail.code ?? 'http_error', detail.message ?? `The server answered ${response.status}.`);
  }
  return body;
}

/** Creates a match; `bot` (a bot kind) puts a server-hosted bot in `botSeat`. → {id, links, ...} */
export function createMatch({ bot = null, botSeat = 1 } = {}) {
  const body = bot ? { bot, bot_seat: botSeat } : {};
  return request('/api/matches', { method: 'POST', body: JSON.stringify(body) });
}

/** Matches with a free seat. → [{id, phase, players, spectators, ...}] */
export async function openMatches() {
  return (await request('/api/matches')).matches;
}

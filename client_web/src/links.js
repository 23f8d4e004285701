// Match links are the page's own URL: "/?match=ID&seat=0" (a seat), "/?match=ID" (the first free
// seat), "/?match=ID&spectate=1" (watch) — the forms the server's POST /api/matches hands out.

const MATCH_ID = /^[A-Za-z0-9_-]{1,32}$/; // as the server validates it (net/protocol.py)

/** The posture editor's page. */
export const EDITOR_LINK = '/?editor=1';

/**
 * What a URL asks for: `{kind: 'lobby'}`, `{kind: 'editor'}` ("/?editor=1"), `{kind: 'match', matchId,
 * seat, spectate}`, or `{kind: 'bad', reason}` for a link that cannot be right, so the lobby can say so.
 */
export function parseLink(search) {
  const params = new URLSearchParams(search);
  if (!params.has('match')) return params.get('editor') === '1' ? { kind: 'editor' } : { kind: 'lobby' };
  const matchId = params.get('match');
  if (!MATCH_ID.test(matchId)) return { kind: 'bad', reason: 'This match link is broken: the match id is not valid.' };
  const seatText = params.get('seat');
  let seat = null;
  if (seatText !== null) {
    if (seatText !== '0' && seatText !== '1') return { kind: 'bad', reason: 'This match link is broken: the seat must be 0 or 1.' };
    seat = Number(seatText);
  }
  const spectate = params.get('spectate') === '1';
  return { kind: 'match', matchId, seat: spectate ? null : seat, spectate };
}

/** An absolute link for sharing (the server's links are paths). */
export function absoluteLink(path, origin = location.origin) {
  return new URL(path, origin).href;
}

/** The websocket URL for a path on this page's server (ws: beside http:, wss: beside https:). */
export function websocketUrl(path, loc = location) {
  return `${loc.protocol === 'https:' ? 'wss:' : 'ws:'}//${loc.host}${path}`;
}

/**
 * The websocket URL of a match: the `ws` its lookup (GET /api/matches/{id}) names when that is an
 * absolute ws:/wss: URL — in a cluster, the process running the match, which may not be this page's —
 * else this page's own `path`.
 */
export function matchSocketUrl(lookupWs, path, loc = location) {
  return typeof lookupWs === 'string' && /^wss?:\/\/[^/]/.test(lookupWs) ? lookupWs : websocketUrl(path, loc);
}

/** Seat tokens survive a reload of the tab (sessionStorage: one per tab, so two tabs are two players). */
export const seatTokens = {
  key: (matchId) => `topowrestle.token.${matchId}`,
  get(matchId) {
    try { return sessionStorage.getItem(this.key(matchId)); } catch { return null; }
  },
  set(matchId, token) {
    try { sessionStorage.setItem(this.key(matchId), token); } catch { /* private mode: no resume after reload */ }
  },
  clear(matchId) {
    try { sessionStorage.removeItem(this.key(matchId)); } catch { /* nothing stored */ }
  },
};

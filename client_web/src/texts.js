// Human words for the server's machine-readable refusals and close codes (shared/protocol.md), so a
// player who hits a full match, a stale link or a dead server is told what happened and what to do.

import { CloseCode } from './close-codes.js';

const REFUSALS = {
  match_not_found: 'This match does not exist (any more). The link may be old or mistyped: start a new match.',
  match_full: 'This match is full: both seats are taken. You can still watch it.',
  seat_taken: 'That seat is already taken. You can still watch the match.',
  bad_token: 'Your seat in this match has expired (more than 30 s away) or was forfeited.',
  replaced: 'You opened this match in another tab or window, which took over your seat.',
  match_closed: 'This match has ended and was closed.',
  bad_protocol: 'This page is out of date with the server: reload it.',
  join_timeout: 'The server gave up waiting for this page to join. Try again.',
  server_full: 'The server is full right now. Try again in a moment.',
  too_slow: 'The connection was too slow to keep up with the match.',
  abuse: 'The server closed the connection after too many invalid messages.',
};

const CLOSES = {
  [CloseCode.POLICY]: REFUSALS.abuse,
  [CloseCode.BAD_HELLO]: REFUSALS.bad_protocol,
  [CloseCode.MATCH_NOT_FOUND]: REFUSALS.match_not_found,
  [CloseCode.SEAT_UNAVAILABLE]: REFUSALS.match_full,
  [CloseCode.BAD_TOKEN]: REFUSALS.bad_token,
  [CloseCode.REPLACED]: REFUSALS.replaced,
  [CloseCode.MATCH_CLOSED]: REFUSALS.match_closed,
};

/** Why a connection ended for good: the server's error code if it sent one, else its close code. */
export function closeText(code, error) {
  if (error?.code && REFUSALS[error.code]) return REFUSALS[error.code];
  if (CLOSES[code]) return CLOSES[code];
  if (code === CloseCode.NORMAL) return 'The match connection was closed.';
  return `The connection to the match ended (code ${code}).`;
}

/** Whether a failed join may still be watched (the match exists but has no seat for you). */
export function canSpectateAfter(code, error) {
  return error?.code === 'match_full' || error?.code === 'seat_taken' || (code === CloseCode.SEAT_UNAVAILABLE && !error);
}

/** Shown while the connection is being retried. */
export function retryText(delayMs, attempt) {
  const seconds = (delayMs / 1000).toFixed(delayMs < 1000 ? 1 : 0);
  const when = attempt > 1 ? ` (next try in ${seconds} s)` : '';
  return `Reconnecting…${when} The match is paused for both of you; your seat is held for 30 s.`;
}

/** Game refusals are ordinary (racing the other player); a short toast is enough. */
export function refusalToast(error) {
  switch (error.code) {
    case 'not_available': return 'That move is no longer available.';
    case 'switch_not_possible': return 'You cannot switch to that move from here.';
    case 'not_attacker': return 'IK mode is for the attacker during an attack.';
    case 'wrong_phase': return 'Not possible right now.';
    case 'fsm_unavailable': return 'This server has no hold table (FSM) built: attacks are off.';
    case 'rate_limited': return null; // a burst of drags; nothing the player needs to hear about
    case 'unknown_drag': return null; // a drag ended by the server (phase change) while the pointer moved
    case 'join_timeout': return REFUSALS.join_timeout;
    // Other refusals are the server's wording for developers (protocol.md §7): not for the player.
    default: return 'The server did not accept that just now.';
  }
}

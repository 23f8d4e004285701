// The websocket close codes of shared/protocol.md ("Close codes" and §10), named once for the client:
// the server's (server/topowrestle/match/errors.py, CloseCode) and the two this client uses itself.

export const CloseCode = Object.freeze({
  NORMAL: 1000, // the client left, or was told to leave
  ABNORMAL: 1006, // no close frame: the link broke (set by the browser, never sent)
  POLICY: 1008, // persistent protocol violations
  TOO_BIG: 1009, // a frame above max_frame_bytes
  TRY_AGAIN: 1013, // the server is full (connections, editor sessions)
  JOIN_TIMEOUT: 4000,
  BAD_HELLO: 4001, // the first message was not a valid join or resume
  MATCH_NOT_FOUND: 4004,
  SEAT_UNAVAILABLE: 4009, // seat taken, match full, spectators full
  BAD_TOKEN: 4010,
  REPLACED: 4011, // the seat was resumed from another connection
  MATCH_CLOSED: 4012,
  TOO_SLOW: 4013,
  IDLE: 4014, // posture editor: nothing sent for editor_idle_s
  SILENT: 4999, // this client gave up on a link that stayed silent (its own code, private range)
});

/** The game socket's close codes after which reconnecting cannot help. */
export const FINAL_CLOSE_CODES = new Set([
  CloseCode.NORMAL, CloseCode.POLICY, CloseCode.TOO_BIG, CloseCode.BAD_HELLO, CloseCode.MATCH_NOT_FOUND,
  CloseCode.SEAT_UNAVAILABLE, CloseCode.BAD_TOKEN, CloseCode.REPLACED, CloseCode.MATCH_CLOSED,
]);

// Where to stand for a hold, as pure functions (no three.js, so the rules are unit-tested): each
// move's start placement (welcome.moves: `relation` and `distance`, relative to the defender's root
// frame; shared/moves/README.md) in world coordinates around the opponent, and which one the floor
// marker shows — the nearest hold you are not offered yet, chosen with a little hysteresis so the
// marker does not flicker between spots as you walk.

/** relation → the attacker's offset direction in the defender's root frame (forward, left) and its
 *  heading relative to the defender's: the server's table (control/placement.py PLACEMENTS). */
export const PLACEMENTS = {
  behind: { forward: -1, left: 0, turn: 0 },
  front: { forward: 1, left: 0, turn: Math.PI },
  left: { forward: 0, left: 1, turn: -Math.PI / 2 },
  right: { forward: 0, left: -1, turn: Math.PI / 2 },
};
/** A spot shows once your root is this close to it (m)... */
export const NEAR_M = 1.5;
/** ...and stays until you are this far (m): no on-off flicker at the edge. */
export const KEEP_M = 1.8;
/** Another spot takes over only when it is this much nearer (m) than the one shown. */
export const SWITCH_MARGIN_M = 0.2;
/** Phases in which the marker may show: free play (no attack under way). */
const SHOWN_IN = new Set(['free', 'engaged']);

/** The world root {x, y, yaw} the attacker starts from for a move at `relation`, `distance` m from a
 *  defender whose root is `defender` {x, y, yaw} (yaw 0 faces +x, counter-clockwise; protocol.md `q`). */
export function placementSpot(relation, distance, defender) {
  const p = PLACEMENTS[relation];
  if (!p) return null;
  const c = Math.cos(defender.yaw);
  const s = Math.sin(defender.yaw);
  return {
    x: defender.x + distance * (c * p.forward - s * p.left),
    y: defender.y + distance * (s * p.forward + c * p.left),
    yaw: Math.atan2(Math.sin(defender.yaw + p.turn), Math.cos(defender.yaw + p.turn)),
  };
}

/**
 * The catalogue's attacks grouped by where they start: moves of one relation whose distances round to
 * the same decimetre share a spot (the rear holds start 0.28–0.30 m back: one marker, not five).
 * Counter moves are left out (never offered in free play). `catalogue`: Map name → move (or an array).
 * → [{key, relation, distance, moves: [move, ...]}] in catalogue order.
 */
export function placementGroups(catalogue) {
  const groups = new Map();
  for (const move of catalogue.values()) {
    if (move.counter || !PLACEMENTS[move.relation] || !Number.isFinite(move.distance)) continue;
    const key = `${move.relation}:${Math.round(move.distance * 10)}`;
    if (!groups.has(key)) groups.set(key, { key, relation: move.relation, distance: move.distance, moves: [] });
    groups.get(key).moves.push(move);
  }
  return [...groups.values()];
}

/** The marker's words: the first hold's display name, and how many more start from the same spot. */
export function placementLabel(moves) {
  const first = moves[0]?.display_name ?? moves[0]?.name ?? '';
  return moves.length > 1 ? `${first} +${moves.length - 1}` : first;
}

/** A root {x, y, yaw} from a configuration `q` (root x, y, z, yaw first; protocol.md). */
export function rootOf(q) {
  return { x: q[0], y: q[1], yaw: q[3] };
}

/**
 * Chooses the spot the floor marker shows, frame after frame, with hysteresis: it appears within
 * `NEAR_M` of your root, stays until `KEEP_M`, and yields to another spot only `SWITCH_MARGIN_M` nearer.
 */
export class PlacementChooser {
  constructor(catalogue) {
    this.groups = placementGroups(catalogue);
    this.shownKey = null;
  }

  /**
   * `mine`, `opponent`: roots {x, y, yaw}; `offered`: the move names you may pick now (the snapshot's
   * `moves`); `phase`: the snapshot's phase. → null (nothing to show) or
   * {key, x, y, yaw, away (from your root, m), relation, distance (the placement's, m), moves: [move], label}.
   * Hidden while you are offered a move (its icon shows instead) and outside free play (an attack).
   */
  choose({ mine, opponent, offered = [], phase }) {
    if (!SHOWN_IN.has(phase) || offered.length > 0 || !mine || !opponent) {
      this.shownKey = null;
      return null;
    }
    const candidates = this.groups.map((group) => {
      const spot = placementSpot(group.relation, group.distance, opponent);
      return { ...group, ...spot, away: Math.hypot(spot.x - mine.x, spot.y - mine.y) };
    });
    const shown = candidates.find((c) => c.key === this.shownKey && c.away <= KEEP_M) ?? null;
    let best = null;
    for (const c of candidates) if (c.away <= NEAR_M && (!best || c.away < best.away)) best = c;
    let pick = shown;
    if (best && (!shown || best.away < shown.away - SWITCH_MARGIN_M)) pick = best;
    this.shownKey = pick?.key ?? null;
    if (!pick) return null;
    return {
      key: pick.key, x: pick.x, y: pick.y, yaw: pick.yaw, away: pick.away, relation: pick.relation, distance: pick.distance,
      moves: pick.moves, label: placementLabel(pick.moves),
    };
  }
}

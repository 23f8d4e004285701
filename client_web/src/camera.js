// Where the camera looks, as pure functions of the wrestlers' poses (no three.js here, so the rules are
// unit-tested): a player's camera keeps its own wrestler in view whichever way it walks (forwards,
// backwards, sideways), a spectator's frames both; heads get a nose so anyone can tell where a
// wrestler looks.

/** The camera never looks from under the mat nor straight down (OrbitControls' polar angle, radians). */
export const MIN_POLAR = Math.PI * 0.12;
export const MAX_POLAR = Math.PI * 0.47;
/** How far toward the opponent a player's camera centre sits (0: on your wrestler, 0.5: midway). */
export const OPPONENT_SHARE = 0.3;

/**
 * The point (x, y) the orbit centre glides to: a player's own wrestler pulled a little toward the
 * opponent; a spectator's midpoint of both. `mine`/`other`: {x, y}; `seat`: null for a spectator.
 */
export function focusPoint(a, b, seat) {
  if (seat === null || seat === undefined) return { x: (a.x + b.x) / 2, y: (a.y + b.y) / 2 };
  const [mine, other] = seat === 1 ? [b, a] : [a, b];
  return { x: mine.x + OPPONENT_SHARE * (other.x - mine.x), y: mine.y + OPPONENT_SHARE * (other.y - mine.y) };
}

/** The camera distance (m) at which both wrestlers, `separation` metres apart, fit in the view. */
export function framingDistance(separation) {
  return 3.2 + 1.5 * separation;
}

/**
 * Where a wrestler's nose goes: in front of the head, facing the way the shoulders face.
 * `pose`: Float32Array of segments × (start xyz, end xyz); `index`: {head, clavicleL, clavicleR} segment
 * indices; `radius`: the head's capsule radius (m). → {x, y, z}.
 */
export function nosePosition(pose, index, radius) {
  const at = (segment, end, k) => pose[segment * 6 + end * 3 + k];
  // Shoulder line: the outer ends of the clavicles; forward is the horizontal perpendicular to it.
  const lx = at(index.clavicleL, 1, 0) - at(index.clavicleR, 1, 0);
  const ly = at(index.clavicleL, 1, 1) - at(index.clavicleR, 1, 1);
  const norm = Math.hypot(lx, ly) || 1;
  const [fx, fy] = [ly / norm, -lx / norm];
  const cx = (at(index.head, 0, 0) + at(index.head, 1, 0)) / 2;
  const cy = (at(index.head, 0, 1) + at(index.head, 1, 1)) / 2;
  const cz = (at(index.head, 0, 2) + at(index.head, 1, 2)) / 2;
  return { x: cx + fx * radius, y: cy + fy * radius, z: cz };
}

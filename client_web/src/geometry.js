// Plain vector maths for capsules, rays and planes: no three.js, so the picking and dragging
// arithmetic is unit-tested in node. Vectors are [x, y, z] arrays or any indexable triple.

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const addScaled = (a, b, s) => [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s];

/** Fraction in [0, 1] of the point on segment [start, end] closest to point p. */
export function fractionAlongSegment(start, end, p) {
  const axis = sub(end, start);
  const lengthSq = dot(axis, axis);
  if (lengthSq === 0) return 0;
  return Math.min(1, Math.max(0, dot(sub(p, start), axis) / lengthSq));
}

/** The point at `fraction` along segment [start, end]. */
export function pointAlong(start, end, fraction) {
  return addScaled(start, sub(end, start), fraction);
}

/**
 * Nearest ray parameter t ≥ 0 at which the ray origin + t·dir (dir unit length) enters the sphere,
 * or null. Used for the capsule's end caps.
 */
function raySphere(origin, dir, centre, radius) {
  const oc = sub(origin, centre);
  const b = dot(oc, dir);
  const c = dot(oc, oc) - radius * radius;
  const disc = b * b - c;
  if (disc < 0) return null;
  const root = Math.sqrt(disc);
  const t = -b - root >= 0 ? -b - root : -b + root;
  return t >= 0 ? t : null;
}

/**
 * Distance along a ray (dir unit length) to its first hit on a capsule — the set of points within
 * `radius` of segment [start, end] — or null when it misses. A capsule is a cylinder plus two
 * spheres; the nearest valid hit of the three is the capsule's.
 */
export function rayCapsule(origin, dir, start, end, radius) {
  const axis = sub(end, start);
  const lengthSq = dot(axis, axis);
  let best = null;
  const consider = (t) => {
    if (t !== null && (best === null || t < best)) best = t;
  };
  if (lengthSq > 0) {
    // Cylinder: solve |(o + t·d − s) − ((o + t·d − s)·â) â|² = r², keep hits between the caps.
    const ao = sub(origin, start);
    const dAxis = dot(dir, axis);
    const oAxis = dot(ao, axis);
    const a = lengthSq - dAxis * dAxis;
    const b = lengthSq * dot(ao, dir) - oAxis * dAxis;
    const c = lengthSq * dot(ao, ao) - oAxis * oAxis - radius * radius * lengthSq;
    const disc = b * b - a * c;
    if (a > 1e-12 && disc >= 0) {
      const root = Math.sqrt(disc);
      for (const t of [(-b - root) / a, (-b + root) / a]) {
        const along = oAxis + t * dAxis;
        if (t >= 0 && along >= 0 && along <= lengthSq) consider(t);
      }
    }
  }
  consider(raySphere(origin, dir, start, radius));
  consider(raySphere(origin, dir, end, radius));
  return best;
}

/**
 * Where the ray origin + t·dir meets the plane through `point` with normal `normal`, or null when
 * the ray is parallel to it or the plane is behind the origin.
 */
export function rayPlane(origin, dir, point, normal) {
  const denom = dot(dir, normal);
  if (Math.abs(denom) < 1e-9) return null;
  const t = dot(sub(point, origin), normal) / denom;
  return t >= 0 ? addScaled(origin, dir, t) : null;
}

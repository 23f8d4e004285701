import { describe, expect, it } from 'vitest';
import { fractionAlongSegment, pointAlong, rayCapsule, rayPlane } from '../src/geometry.js';

describe('fractionAlongSegment', () => {
  it('projects a point onto the segment and clamps to its ends', () => {
    expect(fractionAlongSegment([0, 0, 0], [0, 0, 2], [5, 5, 0.5])).toBeCloseTo(0.25);
    expect(fractionAlongSegment([0, 0, 0], [0, 0, 2], [0, 0, -1])).toBe(0);
    expect(fractionAlongSegment([0, 0, 0], [0, 0, 2], [0, 0, 9])).toBe(1);
  });

  it('is 0 for a degenerate segment', () => {
    expect(fractionAlongSegment([1, 1, 1], [1, 1, 1], [3, 0, 0])).toBe(0);
  });
});

describe('pointAlong', () => {
  it('interpolates between the endpoints', () => {
    expect(pointAlong([0, 0, 0], [2, 4, 6], 0.5)).toEqual([1, 2, 3]);
  });
});

describe('rayCapsule', () => {
  const start = [0, 0, 0];
  const end = [0, 0, 1];
  const r = 0.1;

  it('hits the cylinder side at distance minus radius', () => {
    expect(rayCapsule([-5, 0, 0.5], [1, 0, 0], start, end, r)).toBeCloseTo(4.9);
  });

  it('hits an end cap past the cylinder', () => {
    // Straight down onto the top: the cap's pole at z = 1.1.
    expect(rayCapsule([0, 0, 5], [0, 0, -1], start, end, r)).toBeCloseTo(3.9);
    // Slightly above the cylinder's top edge, sideways: only the hemisphere is there.
    const t = rayCapsule([-5, 0, 1.05], [1, 0, 0], start, end, r);
    expect(t).toBeCloseTo(5 - Math.sqrt(r * r - 0.05 * 0.05));
  });

  it('misses a ray that passes beside it or points away', () => {
    expect(rayCapsule([-5, 0.2, 0.5], [1, 0, 0], start, end, r)).toBeNull();
    expect(rayCapsule([-5, 0, 0.5], [-1, 0, 0], start, end, r)).toBeNull();
    expect(rayCapsule([-5, 0, 1.3], [1, 0, 0], start, end, r)).toBeNull();
  });

  it('reports the exit distance from inside', () => {
    expect(rayCapsule([0, 0, 0.5], [1, 0, 0], start, end, r)).toBeCloseTo(0.1);
  });

  it('handles a ray parallel to the axis', () => {
    expect(rayCapsule([0.05, 0, -3], [0, 0, 1], start, end, r)).toBeCloseTo(3 - Math.sqrt(r * r - 0.05 * 0.05));
  });
});

describe('rayPlane', () => {
  it('meets the plane through a point', () => {
    expect(rayPlane([0, -5, 1], [0, 1, 0], [3, 0, 0], [0, 1, 0])).toEqual([0, 0, 1]);
  });

  it('is null for a parallel ray or a plane behind the origin', () => {
    expect(rayPlane([0, -5, 1], [1, 0, 0], [0, 0, 0], [0, 1, 0])).toBeNull();
    expect(rayPlane([0, -5, 1], [0, -1, 0], [0, 0, 0], [0, 1, 0])).toBeNull();
  });
});

import { describe, expect, it } from 'vitest';
import { DEAD_ZONE, STEP, stickVector, walkFromStick } from '../src/stick.js';

const limits = { speed: 0.8, turnRate: 1.2 };

describe('stickVector', () => {
  it('is zero inside the dead zone and for a thumb at the centre', () => {
    expect(stickVector(0, 0, 60)).toEqual({ x: 0, y: 0 });
    expect(stickVector(60 * DEAD_ZONE * 0.9, 0, 60)).toEqual({ x: 0, y: 0 });
  });

  it('points up for a thumb above the centre (screen y grows downwards)', () => {
    const v = stickVector(0, -60, 60);
    expect(v.x).toBeCloseTo(0);
    expect(v.y).toBeCloseTo(1);
    expect(stickVector(30, 0, 60).x).toBeGreaterThan(0);
  });

  it('rises from zero at the edge of the dead zone and stops at length 1 past the rim', () => {
    const edge = stickVector(60 * DEAD_ZONE * 1.01, 0, 60);
    expect(edge.x).toBeGreaterThan(0);
    expect(edge.x).toBeLessThan(0.02);
    const far = stickVector(300, -400, 60);
    expect(Math.hypot(far.x, far.y)).toBeCloseTo(1);
    expect(far.x / far.y).toBeCloseTo(300 / 400); // the direction is kept (up and right)
  });

  it('never gives NaN (a zero-sized stick)', () => {
    expect(stickVector(5, 5, 0)).toEqual({ x: 0, y: 0 });
  });
});

describe('walkFromStick', () => {
  it('walks with the vertical axis and turns with the horizontal one, right turning clockwise', () => {
    expect(walkFromStick({ x: 0, y: 1 }, limits)).toEqual([0.8, 0, 0]);
    expect(walkFromStick({ x: 0, y: -1 }, limits)).toEqual([-0.8, 0, 0]);
    expect(walkFromStick({ x: 1, y: 0 }, limits)).toEqual([0, 0, -1.2]);
    expect(walkFromStick({ x: -1, y: 0 }, limits)).toEqual([0, 0, 1.2]);
  });

  it('rounds to steps so a wobbling thumb sends the same intent, and gives no -0', () => {
    const a = walkFromStick({ x: 0.01, y: 0.5 + STEP / 4 }, limits);
    const b = walkFromStick({ x: -0.02, y: 0.5 - STEP / 4 }, limits);
    expect(a).toEqual(b);
    expect(Object.is(a[2], -0)).toBe(false);
    expect(walkFromStick({ x: -0.01, y: -0.01 }, limits).every((v) => Object.is(v, 0))).toBe(true);
  });

  it('stays within the limits whatever it is given', () => {
    const [f, l, t] = walkFromStick({ x: 5, y: -7 }, limits);
    expect([f, l, t]).toEqual([-0.8, 0, -1.2]);
  });
});

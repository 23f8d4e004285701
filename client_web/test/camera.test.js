import { describe, expect, it } from 'vitest';
import { focusPoint, framingDistance, MAX_POLAR, MIN_POLAR, nosePosition, OPPONENT_SHARE } from '../src/camera.js';

describe('camera', () => {
  it('centres a player on its own wrestler, pulled a little toward the opponent; a spectator on both', () => {
    const a = { x: 0, y: 0 };
    const b = { x: 2, y: 0 };
    expect(focusPoint(a, b, 0)).toEqual({ x: 2 * OPPONENT_SHARE, y: 0 });
    expect(focusPoint(a, b, 1)).toEqual({ x: 2 - 2 * OPPONENT_SHARE, y: 0 });
    expect(focusPoint(a, b, null)).toEqual({ x: 1, y: 0 });
  });

  it('backs off to frame wrestlers far apart, and never looks straight down or from below', () => {
    expect(framingDistance(3)).toBeGreaterThan(framingDistance(1));
    expect(MIN_POLAR).toBeGreaterThan(0.05 * Math.PI);
    expect(MAX_POLAR).toBeLessThan(Math.PI / 2);
  });

  it('puts the nose in front of the head, the way the shoulders face', () => {
    // Segments 0 head (z 1.5 → 1.7), 1 left clavicle ending at y +0.2, 2 right clavicle ending at y −0.2:
    // a wrestler facing +x.
    const pose = new Float32Array([0, 0, 1.5, 0, 0, 1.7, 0, 0, 1.4, 0, 0.2, 1.4, 0, 0, 1.4, 0, -0.2, 1.4]);
    const nose = nosePosition(pose, { head: 0, clavicleL: 1, clavicleR: 2 }, 0.1);
    expect(nose.x).toBeCloseTo(0.1);
    expect(nose.y).toBeCloseTo(0);
    expect(nose.z).toBeCloseTo(1.6);
  });
});

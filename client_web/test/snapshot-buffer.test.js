import { describe, expect, it } from 'vitest';
import { lerpInto, ServerClock, SnapshotBuffer } from '../src/snapshot-buffer.js';

const snap = (time, a, b = a) => ({ time, poses: [Float32Array.of(a, 2 * a), Float32Array.of(b, -b)] });

describe('SnapshotBuffer.sample', () => {
  it('blends the two snapshots around the render time', () => {
    const buffer = new SnapshotBuffer();
    buffer.push(snap(1.0, 0));
    buffer.push(snap(2.0, 10));
    const { poses, alpha, from, to } = buffer.sample(1.25);
    expect(alpha).toBeCloseTo(0.25);
    expect([from.time, to.time]).toEqual([1.0, 2.0]);
    expect(Array.from(poses[0])).toEqual([2.5, 5]);
    expect(Array.from(poses[1])).toEqual([2.5, -2.5]);
  });

  it('picks the right pair among many', () => {
    const buffer = new SnapshotBuffer();
    for (let k = 0; k < 10; k += 1) buffer.push(snap(k / 30, k));
    expect(buffer.sample(4.5 / 30).poses[0][0]).toBeCloseTo(4.5);
    expect(buffer.sample(7.9 / 30).poses[0][0]).toBeCloseTo(7.9, 4);
  });

  it('holds the newest pose after the end and the oldest before the start (no extrapolation)', () => {
    const buffer = new SnapshotBuffer();
    buffer.push(snap(1.0, 0));
    buffer.push(snap(2.0, 10));
    expect(buffer.sample(5.0).poses[0][0]).toBe(10);
    const fresh = new SnapshotBuffer();
    fresh.push(snap(1.0, 0));
    fresh.push(snap(2.0, 10));
    expect(fresh.sample(0.5).poses[0][0]).toBe(0);
  });

  it('returns null while empty and the only pose with one snapshot', () => {
    const buffer = new SnapshotBuffer();
    expect(buffer.sample(1)).toBeNull();
    buffer.push(snap(3, 7));
    expect(buffer.sample(1).poses[0][0]).toBe(7);
    expect(buffer.sample(9).poses[0][0]).toBe(7);
  });

  it('drops duplicated and reordered snapshots', () => {
    const buffer = new SnapshotBuffer();
    expect(buffer.push(snap(1, 1))).toBe(true);
    expect(buffer.push(snap(2, 2))).toBe(true);
    expect(buffer.push(snap(2, 99))).toBe(false);
    expect(buffer.push(snap(1.5, 99))).toBe(false);
    expect(buffer.size).toBe(2);
    expect(buffer.sample(2).poses[0][0]).toBe(2);
  });

  it('keeps at most `capacity` snapshots and prunes what rendering has passed', () => {
    const buffer = new SnapshotBuffer({ capacity: 4 });
    for (let k = 0; k < 10; k += 1) buffer.push(snap(k, k));
    expect(buffer.size).toBe(4);
    buffer.sample(8.5);
    expect(buffer.items.map((s) => s.time)).toEqual([8, 9]);
  });

  it('reuses its output arrays from frame to frame', () => {
    const buffer = new SnapshotBuffer();
    buffer.push(snap(0, 0));
    buffer.push(snap(1, 1));
    const first = buffer.sample(0.2).poses;
    const second = buffer.sample(0.4).poses;
    expect(second[0]).toBe(first[0]);
    expect(second[0][0]).toBeCloseTo(0.4);
  });
});

describe('lerpInto', () => {
  it('writes a + (b − a)·t element-wise', () => {
    const out = new Float32Array(3);
    lerpInto(out, [0, 1, -2], [4, 1, 2], 0.75);
    expect(Array.from(out)).toEqual([3, 1, 1]);
  });
});

describe('ServerClock', () => {
  it('maps local time to server time after the first snapshot', () => {
    const clock = new ServerClock();
    expect(clock.ready).toBe(false);
    clock.observe(100.0, 5000); // server 100 s at local 5 s
    expect(clock.ready).toBe(true);
    expect(clock.serverTimeAt(6000)).toBeCloseTo(101.0);
  });

  it('follows the least-delayed snapshots: jitter barely moves it', () => {
    const clock = new ServerClock();
    // Snapshots every 1/30 s, one-way delay 20 ms plus up to 30 ms of jitter.
    let seed = 1;
    const random = () => { seed = (seed * 16807) % 2147483647; return seed / 2147483647; };
    for (let k = 0; k < 300; k += 1) {
      const serverTime = 50 + k / 30;
      const arrivalMs = (serverTime - 50) * 1000 + 20 + 30 * random();
      clock.observe(serverTime, arrivalMs);
    }
    const offset = clock.offset - 50; // true offset is 50 s; estimate lags by the smallest delays
    expect(offset).toBeLessThan(-0.019);
    expect(offset).toBeGreaterThan(-0.035);
  });

  it('starts over on a jump larger than a second (a new server clock)', () => {
    const clock = new ServerClock();
    clock.observe(100, 0);
    clock.observe(5, 33);
    expect(clock.serverTimeAt(33)).toBeCloseTo(5);
  });
});

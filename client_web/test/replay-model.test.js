import { describe, expect, it } from 'vitest';
import {
  eventsBetween, frameIndexAt, markerSeekTime, markerView, PlaybackClock, replayLink, replayPath, sampleAt, SPEEDS, timeText,
} from '../src/replay-model.js';
import { replaySummary } from '../src/replay-history.js';

const frame = (time, value, extra = {}) => ({ time, poses: [new Float32Array([value, value]), new Float32Array([-value, 0])], ...extra });

describe('replay links', () => {
  it('reads the replay id and the start time', () => {
    expect(replayLink('?replay=12')).toEqual({ id: 12, t: 0 });
    expect(replayLink('?replay=7&t=3.5')).toEqual({ id: 7, t: 3.5 });
    expect(replayLink('?replay=7&t=-1')).toEqual({ id: 7, t: 0 });
    expect(replayLink('?replay=7&t=abc')).toEqual({ id: 7, t: 0 });
    expect(replayLink('?match=abc')).toBeNull();
  });
  it('refuses ids that are not positive integers', () => {
    for (const bad of ['0', '-3', 'abc', '1e3', '', '01']) expect(replayLink(`?replay=${bad}`).bad).toMatch(/not valid/);
  });
  it('shares a path that opens at the moment', () => {
    expect(replayPath(4)).toBe('/?replay=4');
    expect(replayPath(4, 12.345)).toBe('/?replay=4&t=12.3');
  });
});

describe('frames at a time', () => {
  const frames = [frame(0, 0), frame(1, 10), frame(2, 20), frame(4, 40)];
  it('finds the last frame at or before t', () => {
    expect([-1, 0, 0.5, 1, 3.9, 4, 9].map((t) => frameIndexAt(frames, t))).toEqual([0, 0, 0, 1, 2, 3, 3]);
    expect(frameIndexAt([], 1)).toBe(-1);
  });
  it('blends the poses between neighbours and holds at the ends', () => {
    const out = [new Float32Array(2), new Float32Array(2)];
    const mid = sampleAt(frames, 3, out);
    expect(Array.from(mid.poses[0])).toEqual([30, 30]);
    expect(Array.from(mid.poses[1])).toEqual([-30, 0]);
    expect(mid.frame).toBe(frames[2]);
    expect(Array.from(sampleAt(frames, 10, out).poses[0])).toEqual([40, 40]);
    expect(sampleAt([], 1, out)).toBeNull();
  });
});

describe('the playback clock', () => {
  it('advances by real time times the speed and stops at the end', () => {
    const clock = new PlaybackClock(2);
    clock.play();
    clock.tick(1000);
    clock.setSpeed(4);
    expect(clock.tick(1100)).toBeCloseTo(0.4);
    clock.setSpeed(0.25);
    expect(clock.tick(1300)).toBeCloseTo(0.45);
    clock.setSpeed(3); // not offered: back to 1×
    expect(clock.speed).toBe(1);
    clock.seek(1.9);
    clock.tick(2000);
    expect(clock.tick(2200)).toBe(2);
    expect(clock.playing).toBe(false);
    clock.play();
    expect(clock.time).toBe(0); // play at the end starts over
  });
  it('clamps seeks and caps a long gap', () => {
    const clock = new PlaybackClock(10);
    clock.seek(-4);
    expect(clock.time).toBe(0);
    clock.seek(40);
    expect(clock.time).toBe(10);
    clock.seek(0);
    clock.play();
    clock.tick(0);
    expect(clock.tick(60_000)).toBeCloseTo(0.25);
    expect(SPEEDS).toEqual([0.25, 0.5, 1, 2, 4]);
  });
});

describe('markers and events', () => {
  it('places markers along the timeline and jumps just before the event', () => {
    const lock = { time: 5, tick: 400, kind: 'lock', seat: 0, move: 'rear_choke' };
    expect(markerView(lock, 20, (m) => m.toUpperCase())).toEqual({ at: 0.25, label: 'Lock · REAR_CHOKE · player 1 at 5.0 s' });
    expect(markerView({ ...lock, time: 30 }, 20).at).toBe(1);
    expect(markerSeekTime(lock, 60)).toBeCloseTo(5 - 1 / 120);
    expect(markerSeekTime({ ...lock, time: 0 }, 60)).toBe(0);
  });
  it('lists the events playback just passed', () => {
    const events = [{ time: 1 }, { time: 2 }, { time: 3 }];
    expect(eventsBetween(events, 1, 2.5)).toEqual([{ time: 2 }]);
    expect(eventsBetween(events, 2.5, 1)).toEqual([]);
  });
  it('writes times and summaries', () => {
    expect(timeText(65.34)).toBe('1:05.3');
    const replay = { players: [{ name: 'Ann' }, { name: '' }], duration_s: 12, status: 'finished',
      result: { winner: 0, reason: 'points', score: [1, 0] }, moves: ['rear_choke'] };
    expect(replaySummary(replay)).toBe('Ann vs Player 2 · 0:12.0 · Ann won 1–0 (points) · rear_choke');
    expect(replaySummary({ ...replay, result: null, status: 'interrupted', moves: [] })).toBe('Ann vs Player 2 · 0:12.0 · cut off (server stopped)');
  });
});

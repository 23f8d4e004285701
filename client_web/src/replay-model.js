// A replay as data, without the DOM: its link, the playback clock, the frame at a time and the
// interpolated poses, the timeline's markers. replay-view.js draws; everything here is unit-tested.

import { lerpInto } from './snapshot-buffer.js';

/** Playback speeds offered (× real time). */
export const SPEEDS = [0.25, 0.5, 1, 2, 4];

/**
 * The replay a URL asks for ("/?replay=ID[&t=SECONDS]"): `{id, t}`, `{bad: reason}` for a broken one,
 * or null when the URL is not a replay link.
 */
export function replayLink(search) {
  const params = new URLSearchParams(search);
  if (!params.has('replay')) return null;
  const text = params.get('replay');
  if (!/^[1-9][0-9]{0,17}$/.test(text)) return { bad: 'This replay link is broken: the replay id is not valid.' };
  const t = Number(params.get('t') ?? 0);
  return { id: Number(text), t: Number.isFinite(t) && t > 0 ? t : 0 };
}

/** The share link of replay `id` at `t` seconds (omitted at 0), as a path. */
export function replayPath(id, t = 0) {
  return `/?replay=${id}${t > 0.05 ? `&t=${t.toFixed(1)}` : ''}`;
}

/** Index of the last frame with `time ≤ t` (0 before the first), by bisection; frames sorted by time. */
export function frameIndexAt(frames, t) {
  let lo = 0;
  let hi = frames.length - 1;
  if (hi < 0) return -1;
  if (t >= frames[hi].time) return hi;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (frames[mid].time <= t) lo = mid; else hi = mid - 1;
  }
  return lo;
}

/**
 * The poses at time `t` (s): the blend of the frames just before and after it (held at the ends),
 * written into `out` (arrays shaped like a frame's poses, reused) — and the frame whose HUD holds then.
 */
export function sampleAt(frames, t, out) {
  const i = frameIndexAt(frames, t);
  if (i < 0) return null;
  const from = frames[i];
  const to = frames[Math.min(i + 1, frames.length - 1)];
  const alpha = to === from ? 0 : Math.min(1, Math.max(0, (t - from.time) / (to.time - from.time)));
  for (let w = 0; w < out.length; w += 1) lerpInto(out[w], from.poses[w], to.poses[w], alpha);
  return { poses: out, frame: from };
}

/** The markers' place along the timeline, 0..1, and a label for the tooltip. */
export function markerView(marker, duration, moveTitle = (name) => name) {
  const at = duration > 0 ? Math.min(1, Math.max(0, marker.time / duration)) : 0;
  const who = marker.seat === null || marker.seat === undefined ? '' : ` · player ${marker.seat + 1}`;
  const move = marker.move ? ` · ${moveTitle(marker.move)}` : '';
  const text = { round_started: 'Round', move_started: 'Attack', move_switched: 'Switch', lock: 'Lock', escape: 'Escape',
    round_over: 'Round over', match_over: 'End', forfeit: 'Forfeit', player_left: 'Left', seat_forfeited: 'Forfeit' }[marker.kind] ?? marker.kind;
  return { at, label: `${text}${move}${who} at ${marker.time.toFixed(1)} s` };
}

/**
 * Where a jump to a marker lands: just before its event's tick, so the HUD shows the state the event
 * ended (a lock: the attack at full progress with its lock bar full) and its banner is shown.
 */
export function markerSeekTime(marker, tickHz) {
  return Math.max(0, marker.time - 0.5 / tickHz);
}

/**
 * The playback clock: time in replay seconds, advanced by real time × speed while playing, clamped
 * to [0, duration]; reaching the end pauses.
 */
export class PlaybackClock {
  constructor(duration = 0) {
    this.duration = duration;
    this.time = 0;
    this.speed = 1;
    this.playing = false;
    this.lastMs = null;
  }

  play() {
    if (this.time >= this.duration) this.time = 0; // play at the end starts over
    this.playing = true;
    this.lastMs = null;
  }

  pause() {
    this.playing = false;
  }

  toggle() {
    if (this.playing) this.pause(); else this.play();
  }

  seek(t) {
    this.time = Math.min(this.duration, Math.max(0, t));
    this.lastMs = null;
  }

  setSpeed(speed) {
    this.speed = SPEEDS.includes(speed) ? speed : 1;
  }

  /** Advances to real time `nowMs` (performance.now()); the replay time. */
  tick(nowMs) {
    if (this.playing && this.lastMs !== null) {
      // A long gap (a background tab) advances by at most a quarter second.
      this.time = Math.min(this.duration, this.time + Math.min(250, nowMs - this.lastMs) / 1000 * this.speed);
      if (this.time >= this.duration) this.playing = false;
    }
    this.lastMs = nowMs;
    return this.time;
  }
}

/** Events whose time lies in (from, to]: the ones playback has just passed (for their banners). */
export function eventsBetween(events, from, to) {
  return from < to ? events.filter((e) => e.time > from && e.time <= to) : [];
}

/** "1:05.3" for 65.3 s. */
export function timeText(seconds) {
  const s = Math.max(0, seconds);
  return `${Math.floor(s / 60)}:${(s % 60).toFixed(1).padStart(4, '0')}`;
}

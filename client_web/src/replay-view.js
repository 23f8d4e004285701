// A recorded match played back: "/?replay=ID". The same drawing as a live match (Stage, WrestlerMesh,
// the Hud and hud-model's views) fed from the stored frames instead of a socket, under a player bar:
// play / pause, scrub, speed, camera (free, or either player's view), the timeline's event markers
// (click to jump) and a share link. Frames stream in; playback starts with the first ones.

import { ApiError, getSkeleton } from './api.js';
import { button } from './dom.js';
import { toggleHelp } from './help.js';
import { Hud } from './hud.js';
import { eventMessage, hudView } from './hud-model.js';
import { absoluteLink } from './links.js';
import { moveTitle } from './move-icons.js';
import { decodeSnapshot } from './protocol.js';
import { getMoves, getReplay, streamFrames } from './replay-api.js';
import {
  eventsBetween, markerSeekTime, markerView, PlaybackClock, replayPath, sampleAt, SPEEDS, timeText,
} from './replay-model.js';
import { Stage } from './stage.js';
import { WrestlerMesh } from './wrestler-mesh.js';
import './replay.css';

const $ = (id) => document.getElementById(id);
const NEUTRAL = ['#86b7ea', '#e89a86']; // seat colours while nobody attacks (as a spectator sees them)

export class ReplayView {
  /**
   * @param {{id: number, t: number}} link   the replay and the time to start at
   * @param {{exit: (notice: object|null) => void}} options
   */
  constructor(link, { exit }) {
    Object.assign(this, { link, exit });
    this.root = $('match');
    this.root.hidden = false;
    this.stage = new Stage($('viewport'));
    this.clock = new PlaybackClock(0);
    this.frames = [];
    this.events = [];
    this.view = 'free';
    this.loaded = false;
    this.disposed = false;
    this.shownFrame = null;
    this.abort = new AbortController();
    const noop = () => {};
    this.hud = new Hud({ onPick: noop, onReady: noop, onRematch: noop, onIk: noop, onHelp: toggleHelp, onLeave: () => this.leave() });
    this.hud.connection('Loading the replay…');
    this.hud.hint('Replay · drag to orbit · wheel to zoom · Space play/pause · ←/→ 5 s');
    this.onKey = (event) => this.key(event);
    window.addEventListener('keydown', this.onKey);
    this.load();
    this.stage.start((now) => this.frame(now));
  }

  async load() {
    let replay;
    let skeleton;
    let moves;
    try {
      [replay, skeleton, moves] = await Promise.all([getReplay(this.link.id), getSkeleton(), getMoves()]);
    } catch (error) {
      if (!this.disposed) this.fail(error);
      return;
    }
    if (this.disposed) return;
    this.replay = replay;
    this.rules = replay.rules ?? {};
    this.colors = skeleton.colors;
    this.nSegments = skeleton.segments.length;
    this.catalogue = new Map(moves.map((m) => [m.name, m]));
    this.hud.setCatalogue(this.catalogue, this.colors);
    const radii = skeleton.segments.map((s) => s.radius);
    this.wrestlers = [0, 1].map((s) => new WrestlerMesh(radii, NEUTRAL[s]));
    this.wrestlers.forEach((w) => this.stage.add(w));
    const first = replay.first_tick ?? 0;
    this.events = replay.events.map((e) => ({ ...e, time: Math.max(0, e.tick - first) / replay.tick_hz }));
    this.clock.duration = replay.duration_s;
    this.buildBar(replay);
    try {
      await streamFrames(this.link.id, (batch) => this.addFrames(batch), { signal: this.abort.signal });
      this.loaded = true;
      if (!this.frames.length) this.hud.connection('This replay has no frames yet.', [{ label: 'Back to the lobby', primary: true, onClick: () => this.leave() }]);
      this.clock.duration = this.frames.length ? this.frames[this.frames.length - 1].time : 0;
      this.el.loaded.style.width = '100%';
    } catch (error) {
      if (!this.disposed && error.name !== 'AbortError') this.fail(error);
    }
  }

  fail(error) {
    const text = error instanceof ApiError ? error.message : `The replay could not be loaded: ${error.message}`;
    this.dispose();
    this.exit({ text, tone: 'error' });
  }

  addFrames(batch) {
    const start = this.frames.length === 0;
    for (const raw of batch) this.frames.push(decodeSnapshot(raw, this.nSegments));
    const last = this.frames[this.frames.length - 1];
    this.el.loaded.style.width = `${Math.min(100, (100 * last.time) / Math.max(1e-6, this.clock.duration))}%`;
    if (start) {
      this.out = this.frames[0].poses.map((p) => new Float32Array(p.length));
      this.hud.connection(null);
      const [a, b] = this.frames[0].poses.map(pelvis);
      this.stage.lookFrom(a, b);
      this.clock.seek(this.link.t);
      this.clock.play();
    }
  }

  // ------------------------------------------------------------------ the player bar
  buildBar(replay) {
    const bar = document.createElement('div');
    bar.id = 'replay-bar';
    bar.className = 'panel replay-bar';
    const play = button('Pause', () => this.clock.toggle(), 'primary small-button');
    play.id = 'replay-play';
    const time = document.createElement('span');
    time.id = 'replay-time';
    time.className = 'replay-time small';
    const speed = select('replay-speed', SPEEDS.map((s) => [String(s), `${s}×`]), '1', (v) => this.clock.setSpeed(Number(v)));
    const names = (replay.players ?? []).map((p, s) => p?.name || `Player ${s + 1}`);
    const view = select('replay-view', [['free', 'Free camera'], ['0', `${names[0] ?? 'Player 1'}'s view`],
      ['1', `${names[1] ?? 'Player 2'}'s view`]], 'free', (v) => { this.view = v; });
    const share = button('Share link', () => this.share(), 'small-button');
    share.id = 'replay-share';
    const row = document.createElement('div');
    row.className = 'replay-row';
    row.append(play, time, speed, view, share);

    const timeline = document.createElement('div');
    timeline.className = 'replay-timeline';
    const loaded = document.createElement('div');
    loaded.className = 'replay-loaded';
    const scrub = document.createElement('input');
    Object.assign(scrub, { id: 'replay-scrub', type: 'range', min: '0', max: String(replay.duration_s), step: '0.01', value: '0' });
    scrub.setAttribute('aria-label', 'Replay time');
    scrub.oninput = () => this.clock.seek(Number(scrub.value));
    const markers = document.createElement('div');
    markers.className = 'replay-markers';
    const title = (name) => moveTitle(this.catalogue.get(name) ?? { name });
    for (const marker of replay.markers) {
      const { at, label } = markerView(marker, replay.duration_s, title);
      const m = button('', () => this.jump(marker), `replay-marker ${marker.kind}`, label);
      m.dataset.kind = marker.kind;
      m.style.left = `${at * 100}%`;
      markers.append(m);
    }
    timeline.append(loaded, markers, scrub);
    bar.append(row, timeline);
    document.querySelector('#match .hud-bottom').append(bar);
    this.el = { bar, play, time, scrub, loaded, share };
  }

  /** Jump to a marker: just before its event, paused, with the event's banner. */
  jump(marker) {
    this.clock.seek(markerSeekTime(marker, this.replay.tick_hz));
    this.clock.pause();
    this.shownFrame = null;
    // Only the marker's own event: a lock's round_over and match_over share its tick and would replace its banner.
    const kind = marker.kind === 'forfeit' ? 'match_over' : marker.kind;
    this.announce(this.events.filter((e) => e.tick === marker.tick && e.kind === kind));
  }

  async share() {
    const link = absoluteLink(replayPath(this.link.id, this.clock.time));
    try {
      await navigator.clipboard.writeText(link);
      this.hud.toast('Link copied: it opens the replay at this moment');
    } catch {
      this.hud.toast(link); // no clipboard permission (plain http): show it to copy by hand
    }
    this.el.share.dataset.link = link;
  }

  key(event) {
    // A focused control handles its own keys (Space on a focused Play button presses it once, not twice).
    if (event.target instanceof HTMLInputElement || event.target instanceof HTMLSelectElement || event.target instanceof HTMLButtonElement) return;
    if (event.code === 'Space') { event.preventDefault(); this.clock.toggle(); }
    else if (event.code === 'ArrowLeft') this.clock.seek(this.clock.time - 5);
    else if (event.code === 'ArrowRight') this.clock.seek(this.clock.time + 5);
    else if (event.code === 'KeyH') toggleHelp();
  }

  announce(events) {
    const context = { seat: null, catalogue: this.catalogue, snapshot: this.shownFrame ?? this.frames[0] ?? {} };
    for (const event of events) {
      const shown = eventMessage(event, context);
      if (shown?.banner) this.hud.banner(shown.banner);
      if (shown?.toast) this.hud.toast(shown.toast);
    }
  }

  // ------------------------------------------------------------------ per display frame
  frame(now) {
    if (!this.wrestlers || !this.frames.length) return;
    const before = this.clock.time;
    const lastLoaded = this.frames[this.frames.length - 1].time;
    let t = this.clock.tick(now);
    if (!this.loaded && t > lastLoaded) { t = lastLoaded; this.clock.time = t; } // wait for the stream
    const sample = sampleAt(this.frames, t, this.out);
    sample.poses.forEach((pose, w) => this.wrestlers[w].setPose(pose));
    const [a, b] = sample.poses.map(pelvis);
    if (this.view === 'free') this.stage.follow({ x: (a.x + b.x) / 2, y: (a.y + b.y) / 2 });
    else if (this.view === '0') this.stage.lookFrom(a, b);
    else this.stage.lookFrom(b, a);
    if (this.clock.playing) this.announce(eventsBetween(this.events, before, t));
    if (sample.frame !== this.shownFrame) this.showHud(sample.frame);
    this.el.play.textContent = this.clock.playing ? 'Pause' : 'Play';
    if (document.activeElement !== this.el.scrub) this.el.scrub.value = String(t);
    this.el.time.textContent = `${timeText(t)} / ${timeText(this.clock.duration)}`;
  }

  /** The HUD of the frame's instant, as a spectator saw it then. */
  showHud(frame) {
    this.shownFrame = frame;
    const attacker = frame.attacker;
    this.wrestlers.forEach((w, seat) => {
      const attacking = attacker !== null && attacker !== undefined;
      w.setColor(attacking ? (seat === attacker ? this.colors.attacker : this.colors.defender) : NEUTRAL[seat]);
    });
    const view = hudView({ ...frame, moves: [], result: this.replay.result }, { seat: null, catalogue: this.catalogue, rules: this.rules });
    this.hud.update(view, { seat: null, attacker });
    this.hud.net({ up: true, rttMs: null, tickHz: this.replay.tick_hz, snapHz: this.replay.snapshot_hz });
  }

  leave() {
    this.dispose();
    this.exit(null);
  }

  dispose() {
    if (this.disposed) return;
    this.disposed = true;
    this.abort.abort();
    window.removeEventListener('keydown', this.onKey);
    this.el?.bar.remove();
    this.hud.dispose();
    this.wrestlers?.forEach((w) => w.dispose());
    this.stage.dispose();
    this.root.hidden = true;
  }
}

/** The root of a wrestler's pose: the start of its first segment (the pelvis, skeleton.json). */
function pelvis(pose) {
  return { x: pose[0], y: pose[1] };
}

function select(id, options, value, onChange) {
  const s = document.createElement('select');
  s.id = id;
  s.className = 'small';
  for (const [v, label] of options) s.append(new Option(label, v, v === value, v === value));
  s.onchange = () => onChange(s.value);
  return s;
}

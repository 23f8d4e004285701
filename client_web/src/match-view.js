// One match on screen: wires the connection to the snapshot buffer, the 3D wrestlers, the pointer
// and keyboard controls and the HUD. Server messages flow in (welcome, snapshot, event, error);
// intents flow out (drags, walk, picks, IK, ready/rematch). Nothing here simulates: the pose drawn
// is always the server's, about two snapshot intervals late and interpolated.

import { Mesh, MeshBasicMaterial, MeshStandardMaterial, RingGeometry, SphereGeometry } from 'three';
import { focusPoint, framingDistance, nosePosition, OPPONENT_SHARE } from './camera.js';
import { CloseCode } from './close-codes.js';
import { Connection } from './connection.js';
import { DragController } from './drag.js';
import { pointAlong } from './geometry.js';
import { toggleHelp } from './help.js';
import { Hud } from './hud.js';
import { controlsHint, eventMessage, hudView, lostPickText } from './hud-model.js';
import { Keyboard } from './keyboard.js';
import { matchStatus } from './api.js';
import { matchSocketUrl, seatTokens } from './links.js';
import { decodeSnapshot, messages } from './protocol.js';
import { offerReplay } from './replay-history.js';
import { RateMeter } from './rates.js';
import { ServerClock, SnapshotBuffer } from './snapshot-buffer.js';
import { PlacementChooser, rootOf } from './placement.js';
import { PlacementMarker, Stage } from './stage.js';
import { Stick, touchFirst } from './stick.js';
import { canSpectateAfter, closeText, refusalToast, retryText } from './texts.js';
import { WrestlerMesh } from './wrestler-mesh.js';

const WS_PATH = '/ws';
/** Before anyone attacks there are no roles, so no yellow/purple yet: you and the other one. */
const FREE_COLORS = { yours: '#86b7ea', theirs: '#e89a86' };
const DRAG_COLOR = '#ff4b4b'; // the dragged segment in red, as in the paper's Fig. 9
const HOVER_COLOR = '#ffffff';
/** Render this many snapshot intervals behind the newest (docs/architecture.md, “The numbers”). */
const INTERPOLATION_INTERVALS = 2;
/** Events after which the server has ended every drag: the pointer's drags end with them. */
const DRAG_RESETS = new Set(['countdown', 'round_started', 'round_over', 'match_over']);

export class MatchView {
  /**
   * @param {{matchId: string, seat: number|null, spectate: boolean}} link   what the URL asked for
   * @param {(notice: object|null) => void} exit   back to the lobby, with a notice to show there
   * @param {(path: string) => void} navigate      go to another match link (e.g. watch instead)
   */
  constructor(link, { exit, navigate, name = '' }) {
    Object.assign(this, { link, exit, navigate });
    this.root = document.getElementById('match');
    this.root.hidden = false;
    // A finger-first device gets the thumb stick, tap-sized icons and touch hints (stick.js, styles.css).
    this.touch = touchFirst();
    document.body.classList.toggle('touch', this.touch);
    this.stage = new Stage(document.getElementById('viewport'));
    this.buffer = new SnapshotBuffer();
    this.clock = new ServerClock();
    this.tickRate = new RateMeter();
    this.snapshotRate = new RateMeter();
    this.snapshotCount = 0;
    this.welcomeMessage = null;
    this.latest = null;
    this.result = null;
    this.framed = false; // camera placed behind your wrestler yet
    this.lastNetPaint = 0;
    this.hud = new Hud({
      onPick: (move) => this.send(messages.pick(move)),
      onReady: () => this.send(messages.ready()),
      onRematch: () => this.send(messages.rematch()),
      onIk: () => this.toggleIk(),
      onHelp: toggleHelp,
      onLeave: () => this.leave(),
      onCamera: () => this.resetCamera(),
    });
    const role = link.spectate ? 'spectator' : 'player';
    this.connection = new Connection({
      url: matchSocketUrl(null, WS_PATH),
      join: messages.join(link.matchId, { role, seat: link.seat, name }),
      token: link.spectate ? null : seatTokens.get(link.matchId),
      onMessage: (m) => this.receive(m),
      onStatus: (s) => this.status(s),
    });
    this.disposed = false;
    this.connect();
    this.stage.start((now) => this.frame(now));
  }

  /** Connects to the process that runs the match (in a cluster it may be another than this page's):
   *  its lookup names it. A failed lookup falls back to this page's socket, which explains the
   *  refusal as usual, except for a match whose process left the cluster: back to the lobby, saying so. */
  async connect() {
    let lookupWs = null;
    try {
      lookupWs = (await matchStatus(this.link.matchId)).ws;
    } catch (error) {
      if (error.detail?.reason === 'process_gone' && !this.disposed) {
        this.dispose();
        this.exit({ text: error.message, tone: 'error' });
        return;
      }
    }
    if (this.disposed) return;
    this.connection.url = matchSocketUrl(lookupWs, WS_PATH);
    this.connection.start();
  }

  get seat() {
    return this.welcomeMessage?.seat ?? null;
  }

  send(message) {
    this.connection.send(message);
  }

  // ------------------------------------------------------------------ server → client
  receive(message) {
    switch (message.type) {
      case 'welcome': return this.welcome(message);
      case 'snapshot': return this.snapshot(message);
      case 'event': return this.event(message);
      case 'error': return this.error(message);
      default: return undefined; // pong is the connection's; anything newer is ignored
    }
  }

  welcome(message) {
    const first = this.welcomeMessage === null;
    this.welcomeMessage = message;
    if (message.token) seatTokens.set(this.link.matchId, message.token);
    this.result = message.state?.result ?? null;
    // A resumed connection may come with another server clock epoch: start the buffer afresh.
    this.buffer.clear();
    this.clock.reset();
    this.tickRate.clear();
    if (first) this.build(message);
  }

  /** Everything that needs the skeleton, the catalogue and the limits from the first welcome. */
  build(welcome) {
    const { skeleton, limits } = welcome;
    this.colors = skeleton.colors;
    this.nSegments = skeleton.segments.length;
    this.catalogue = new Map(welcome.moves.map((m) => [m.name, m]));
    this.delaySeconds = INTERPOLATION_INTERVALS / welcome.snapshot_hz;
    const radii = skeleton.segments.map((s) => s.radius);
    this.wrestlers = [0, 1].map(() => new WrestlerMesh(radii, FREE_COLORS.theirs));
    this.wrestlers.forEach((w) => this.stage.add(w));
    // Your wrestler's blue ring (follows it on the floor), and for a player the yellow "stand here" marker.
    this.marker = new Mesh(new RingGeometry(0.3, 0.36, 48),
      new MeshBasicMaterial({ color: FREE_COLORS.yours, transparent: true, opacity: 0.8, depthWrite: false }));
    this.marker.visible = false;
    this.stage.add(this.marker);
    // A nose on each head: which way a wrestler looks, for players and spectators alike.
    const names = skeleton.segments.map((s) => s.name);
    this.noseIndex = { head: names.indexOf('head'), clavicleL: names.indexOf('clavicle_l'), clavicleR: names.indexOf('clavicle_r') };
    this.headRadius = radii[this.noseIndex.head] ?? 0.1;
    this.noses = Object.values(this.noseIndex).every((k) => k >= 0)
      ? [0, 1].map(() => new Mesh(new SphereGeometry(0.045, 16, 10), new MeshStandardMaterial({ color: 0x2b2633, roughness: 0.5 })))
      : [];
    this.noses.forEach((n) => this.stage.add(n));
    if (this.seat !== null) {
      this.placementChooser = new PlacementChooser(this.catalogue);
      this.placementMarker = new PlacementMarker(this.stage);
    }
    this.hud.setCatalogue(this.catalogue, this.colors);
    this.hud.hint(controlsHint({ spectator: this.seat === null, touch: this.touch }));
    if (this.seat === null) {
      this.keyboard = new Keyboard({ onHelp: toggleHelp, onCamera: () => this.resetCamera() });
      return;
    }
    this.drag = new DragController(this.stage, {
      target: () => this.wrestlers[this.seat],
      bounds: { halfExtent: limits.arena_half_extent_m, floor: limits.arena_floor_m, ceiling: limits.arena_ceiling_m },
      maxDrags: limits.max_drags,
      onStart: (drag, segment, fraction, target) => this.send(messages.dragStart(drag, segment, fraction, target)),
      onMove: (drag, target) => this.send(messages.dragMove(drag, target)),
      onEnd: (drag) => this.send(messages.dragEnd(drag)),
      onHover: () => this.paintHighlights(),
    });
    const walking = { speed: 0.8 * limits.max_walk_speed, turnRate: 0.6 * limits.max_turn_rate };
    const onWalk = (f, l, t) => this.send(messages.walk(f, l, t));
    if (this.touch) this.stick = new Stick(document.getElementById('stick'), { ...walking, onWalk });
    this.keyboard = new Keyboard({
      ...walking,
      onWalk,
      onDigit: (n) => this.hud.moveBar.pickByNumber(n),
      onIk: () => this.toggleIk(),
      onHelp: toggleHelp,
      onCamera: () => this.resetCamera(),
    });
  }

  snapshot(message) {
    if (!this.wrestlers) return;
    const snapshot = decodeSnapshot(message, this.nSegments);
    const now = performance.now();
    this.clock.observe(snapshot.time, now);
    this.buffer.push({ time: snapshot.time, poses: snapshot.poses });
    this.tickRate.add(snapshot.tick, snapshot.time);
    this.snapshotCount += 1;
    this.snapshotRate.add(this.snapshotCount, now / 1000);
    this.latest = snapshot;
    if (!this.framed) this.frameCamera(snapshot.poses);
    this.paintRoles(snapshot.attacker);
    this.paintHighlights();
    this.showPlacement(snapshot);
    const context = { seat: this.seat, catalogue: this.catalogue, rules: this.welcomeMessage.rules };
    this.hud.update(hudView({ ...snapshot, result: this.result, roundResult: this.roundResult ?? null }, context), { seat: this.seat, attacker: snapshot.attacker });
  }

  event(message) {
    if (!this.wrestlers) return; // events before a welcome cannot happen; nothing to show them on
    if (message.kind === 'match_over') {
      this.result = message;
      // The recording is flushed within a second: then the replay can be offered.
      setTimeout(() => { if (!this.disposed) this.replayOffer = offerReplay(this.link.matchId, this.navigate); }, 1500);
    }
    if (message.kind === 'round_over') this.roundResult = message;
    if (message.kind === 'move_started') this.lastStart = { seat: message.seat, at: performance.now() };
    if (message.kind === 'match_started') {
      this.result = null;
      this.replayOffer?.then((button) => button?.remove());
    }
    if (DRAG_RESETS.has(message.kind)) this.drag?.cancelAll({ silent: true });
    const shown = eventMessage(message, { seat: this.seat, catalogue: this.catalogue, snapshot: this.latest ?? {} });
    if (shown?.banner) this.hud.banner(shown.banner);
    if (shown?.toast) this.hud.toast(shown.toast);
  }

  error(message) {
    const text = lostPickText(message, { seat: this.seat, snapshot: this.latest ?? {}, lastStart: this.lastStart ?? null,
      now: performance.now() }) ?? refusalToast(message);
    if (text) this.hud.toast(text);
  }

  status(status) {
    if (status.state === 'open') {
      this.hud.connection(null);
    } else if (status.state === 'retrying') {
      this.drag?.cancelAll({ silent: true }); // the server ends a dropped seat's drags itself
      this.keyboard?.releaseAll();
      this.stick?.releaseAll();
      this.hud.connection(retryText(status.delayMs, status.attempt), [{ label: 'Back to the lobby', onClick: () => this.leave() }]);
    } else if (status.state === 'closed') {
      this.closed(status);
    }
  }

  /** The connection ended for good: explain why, where the player can act on it. */
  closed({ code, error }) {
    const text = closeText(code, error);
    if (error?.code === 'bad_token' || code === CloseCode.BAD_TOKEN) seatTokens.clear(this.link.matchId);
    if (!this.welcomeMessage) {
      // Refused before the match was ever shown (bad link, full match...): say it in the lobby.
      const action = canSpectateAfter(code, error)
        ? { label: 'Watch instead', path: `/?match=${encodeURIComponent(this.link.matchId)}&spectate=1` }
        : undefined;
      this.dispose();
      this.exit({ text, tone: 'error', action });
      return;
    }
    const actions = [{ label: 'Back to the lobby', primary: true, onClick: () => this.leave() }];
    if (code === CloseCode.REPLACED || code === CloseCode.BAD_TOKEN || error?.code === 'bad_token') {
      actions.push({ label: 'Join again', onClick: () => this.navigate(`/?match=${encodeURIComponent(this.link.matchId)}`) });
    }
    this.hud.connection(text, actions);
  }

  // ------------------------------------------------------------------ per frame
  frame(now) {
    if (!this.wrestlers || !this.clock.ready) return;
    const sample = this.buffer.sample(this.clock.serverTimeAt(now) - this.delaySeconds);
    if (!sample) return;
    sample.poses.forEach((pose, w) => this.wrestlers[w].setPose(pose));
    const [a, b] = [0, 1].map((w) => this.pelvis(this.wrestlers[w].pose));
    // A player's camera keeps its own wrestler in view whichever way it walks; a spectator's frames both.
    const spectator = this.seat === null;
    this.stage.follow(focusPoint(a, b, this.seat), 0.1, spectator ? framingDistance(Math.hypot(a.x - b.x, a.y - b.y)) : 0);
    this.noses.forEach((nose, w) => {
      const p = nosePosition(this.wrestlers[w].pose, this.noseIndex, this.headRadius);
      nose.position.set(p.x, p.y, p.z);
    });
    if (this.seat !== null) {
      const mine = this.seat === 0 ? a : b;
      this.marker.position.set(mine.x, mine.y, 0.012);
      this.marker.visible = true;
    }
    this.placementMarker?.update();
    this.drag?.flush(now);
    if (now - this.lastNetPaint > 500) {
      this.lastNetPaint = now;
      this.hud.net({
        up: this.connection.welcomed, rttMs: this.connection.rttMs, tickHz: this.tickRate.rate(),
        snapHz: this.snapshotRate.rate(),
      });
    }
  }

  /** Where to stand for the nearest hold you are not offered yet (placement.js): the yellow floor marker. */
  showPlacement(snapshot) {
    if (!this.placementChooser) return;
    const other = 1 - this.seat;
    const ready = snapshot.q[this.seat]?.length >= 4 && snapshot.q[other]?.length >= 4;
    this.placement = this.placementChooser.choose({
      mine: ready ? rootOf(snapshot.q[this.seat]) : null,
      opponent: ready ? rootOf(snapshot.q[other]) : null,
      offered: snapshot.moves ?? [],
      phase: snapshot.paused ? 'paused' : snapshot.phase,
    });
    this.placementMarker.show(this.placement);
  }

  /** Where a point of a segment of wrestler `seat` is on screen (client pixels): for the browser tests. */
  segmentOnScreen(seat, segment, fraction = 0.5) {
    const [start, end] = this.wrestlers[seat].segment(segment);
    const [x, y, z] = pointAlong(start, end, fraction);
    return this.stage.toClient({ x, y, z });
  }

  /** The root of a wrestler: the start of its first segment (the pelvis, skeleton.json). */
  pelvis(pose) {
    return { x: pose[0], y: pose[1] };
  }

  /** Back to the starting view: behind your wrestler, facing the opponent (C or the HUD's button). */
  resetCamera() {
    if (this.latest) this.frameCamera(this.latest.poses);
  }

  frameCamera(poses) {
    this.framed = true;
    const [a, b] = poses.map((p) => this.pelvis(p));
    // Centred where the camera then follows (camera.js focusPoint): it does not glide after framing.
    if (this.seat === 1) this.stage.lookFrom(b, a, OPPONENT_SHARE);
    else if (this.seat === 0) this.stage.lookFrom(a, b, OPPONENT_SHARE);
    else this.stage.lookFrom(a, b);
  }

  paintRoles(attacker) {
    this.wrestlers.forEach((w, seat) => {
      let color;
      if (attacker !== null && attacker !== undefined) color = seat === attacker ? this.colors.attacker : this.colors.defender;
      else color = seat === (this.seat ?? 0) ? FREE_COLORS.yours : FREE_COLORS.theirs;
      w.setColor(color);
    });
  }

  /** Dragged segments red on both wrestlers (yours from the pointer at once, theirs from the server), hover white. */
  paintHighlights() {
    const tints = [new Map(), new Map()];
    for (const [seat, , segment] of this.latest?.drags ?? []) {
      if (seat !== this.seat) tints[seat].set(segment, DRAG_COLOR);
    }
    if (this.drag && this.seat !== null) {
      const mine = tints[this.seat];
      if (this.drag.hovered !== null) mine.set(this.drag.hovered, HOVER_COLOR);
      for (const segment of this.drag.segments()) mine.set(segment, DRAG_COLOR);
    }
    this.wrestlers.forEach((w, seat) => w.setHighlights(tints[seat]));
  }

  toggleIk() {
    if (this.latest?.attacker === this.seat && this.seat !== null) this.send(messages.ik(!this.latest.ik));
  }

  // ------------------------------------------------------------------ leaving
  leave() {
    if (this.seat !== null) seatTokens.clear(this.link.matchId);
    this.connection.leave();
    this.dispose();
    this.exit(null);
  }

  dispose() {
    this.disposed = true;
    this.replayOffer?.then((button) => button?.remove());
    this.connection.stop();
    this.drag?.dispose();
    this.keyboard?.dispose();
    this.stick?.dispose();
    this.hud.dispose();
    this.wrestlers?.forEach((w) => w.dispose());
    this.placementMarker?.dispose();
    this.stage.dispose();
    this.root.hidden = true;
  }
}

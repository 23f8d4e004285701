// The posture editor page ("/?editor=1"), the paper's Fig. 4: pose both wrestlers by dragging their
// limbs (the server's drag IK moves them; the page only sends drags), pick which chain pairs make the
// hold from the live table of every pair's topology coordinates, optionally grips; or pick the chains
// and move the writhe / center / density sliders and watch the server's attacker QP solve it live
// (WS /ws/editor streams both poses, every tangle's coordinates and the selected tangle's writhe matrix).
// Save stores the draft as a user move (POST /api/editor/moves), then rebuilds the FSM with its
// progress shown; once it succeeds the move is offered in new matches. Nothing here simulates.

import { deleteMove, getEditorInfo, getSkeleton, rebuildJob, saveMove, startRebuild, userMoves } from './api.js';
import { CloseCode } from './close-codes.js';
import { button, listItem } from './dom.js';
import { DragController } from './drag.js';
import {
  addTangle, defaultDraft, displayProblem, draftFromMove, draftMessage, formatValue, gripOf, nameFromDisplay, nameProblem,
  pairTable, placeMessage, placementOf, rebuildText, removeTangle, saveErrorText, saveRequest, setGrip, setPlacement,
  setTangleChains, setTangleValue, sliderSpecs, sliderValue, statusText, targetsFromPairs, togglePair,
} from './editor-model.js';
import { pointAlong } from './geometry.js';
import { drawHeatmap } from './heatmap.js';
import { websocketUrl } from './links.js';
import { float32s } from './protocol.js';
import { ReconnectingSocket } from './socket.js';
import { Stage } from './stage.js';
import { WrestlerMesh } from './wrestler-mesh.js';

const $ = (id) => document.getElementById(id);
/** Drafts go out at most this often while a slider is dragged (the server solves the newest one). */
const SEND_INTERVAL_MS = 50;
const POLL_MS = 500;
const RELATION_LABELS = { behind: 'behind the defender', front: 'in front, facing it', left: 'at its left side', right: 'at its right side' };
const chainLabel = (name) => name.replace('_', ' ');
/** Pose drags go out at most this often each: the editor's inbound budget is 40 messages/s. */
const POSE_SEND_HZ = 20;
const HANDS = ['left_hand', 'right_hand'];

export class EditorView {
  /** @param {{exit: () => void, play: (move: string) => void}} actions  back to the lobby; play against a
   *   bot that aims for `move` */
  constructor({ exit, play }) {
    Object.assign(this, { exit, play });
    this.root = $('editor');
    this.root.hidden = false;
    this.stage = new Stage($('editor-viewport'));
    this.info = null;
    this.draft = null;
    this.selected = 0;
    this.seq = 0;
    this.sentSeq = -1;
    this.frame = null; // the newest editor_frame, decoded
    this.frames = 0;
    this.socket = null; // the live-solve ReconnectingSocket, once the editor info is in
    this.stopped = false;
    this.sendTimer = null;
    this.lastSent = 0;
    this.wrestlers = null;
    this.framed = false;
    this.saving = false;
    this.mode = 'tune'; // or 'pose': the user drags both wrestlers
    this.poseDrags = new Map(); // drag id → {wrestler, segment, fraction}
    this.placeTimer = null;
    $('ed-back').onclick = () => this.exit();
    this.start();
  }

  async start() {
    try {
      const [info, skeleton] = await Promise.all([getEditorInfo(), getSkeleton()]);
      if (this.stopped) return;
      this.info = info;
      this.builtin = info.builtin;
      this.draft = defaultDraft(info);
      this.build(skeleton);
      this.connect();
      this.refreshLibrary();
      if (info.rebuild?.state === 'running') this.follow(info.rebuild).catch(() => {}); // someone else's: show it
    } catch (error) {
      this.message(`The editor cannot start: ${error.message}`, 'error');
    }
  }

  // ------------------------------------------------------------------ controls
  build(skeleton) {
    const radii = skeleton.segments.map((s) => s.radius);
    this.wrestlers = [new WrestlerMesh(radii, skeleton.colors.attacker), new WrestlerMesh(radii, skeleton.colors.defender)];
    this.wrestlers.forEach((w) => this.stage.add(w));
    this.stage.start(() => this.paint(), { onDemand: true });
    this.segmentNames = skeleton.segments.map((s) => s.name);
    const { limits } = this.info;
    this.drag = new DragController(this.stage, {
      target: () => (this.mode === 'pose' ? this.wrestlers : null),
      bounds: { halfExtent: limits.arena_half_extent_m, floor: limits.arena_floor_m, ceiling: limits.arena_ceiling_m },
      maxDrags: 1, // one pointer at a time keeps the drags inside the editor's message budget
      sendHz: POSE_SEND_HZ,
      onStart: (drag, segment, fraction, target, mesh) => {
        const wrestler = this.info.wrestlers[this.wrestlers.indexOf(mesh)];
        this.poseDrags.set(drag, { wrestler, segment, fraction });
        this.sendNow({ type: 'pose_drag', wrestler, drag, segment, fraction, target });
      },
      onMove: (drag, target) => {
        const held = this.poseDrags.get(drag);
        if (held) this.sendNow({ type: 'pose_drag', ...held, drag, target });
      },
      onEnd: (drag) => {
        const held = this.poseDrags.get(drag);
        this.poseDrags.delete(drag);
        if (held) this.sendNow({ type: 'pose_release', wrestler: held.wrestler, drag });
      },
      onHover: () => {},
    });
    $('ed-mode-pose').onclick = () => this.setMode('pose');
    $('ed-mode-tune').onclick = () => this.setMode('tune');
    const extent = this.info.place_extent;
    for (const [key, lo, hi] of [['x', -extent, extent], ['y', -extent, extent], ['yaw', -Math.PI, Math.PI]]) {
      const input = $(`ed-place-${key}`);
      Object.assign(input, { min: lo, max: hi });
      input.oninput = () => this.schedulePlace();
    }
    for (const hand of HANDS) {
      const select = $(`ed-grip-${hand}`);
      const other = HANDS.find((h) => h !== hand);
      select.replaceChildren(option('', '—'), option(`attacker:${other}`, `the other hand (${chainLabel(other)})`),
        ...this.segmentNames.map((name) => option(`defender:${name}`, `defender's ${name.replace('_', ' ')}`)));
      select.onchange = () => {
        const [role, part] = select.value.split(':');
        const to = !select.value ? null : role === 'attacker' ? { attacker: part } : { defender: part, fraction: 0.5 };
        this.update(setGrip(this.draft, hand, to));
      };
    }

    const relation = $('ed-relation');
    relation.replaceChildren(...this.info.relations.map((r) => option(r, RELATION_LABELS[r] ?? r)));
    relation.onchange = () => this.update(setPlacement(this.info, this.draft, relation.value, this.draft.start.distance));
    const distance = $('ed-distance');
    Object.assign(distance, { min: this.info.ranges.distance[0], max: this.info.ranges.distance[1], step: 0.01 });
    distance.oninput = () => this.update(setPlacement(this.info, this.draft, this.draft.start.relation, distance.value));
    $('ed-add').onclick = () => {
      const next = addTangle(this.info, this.draft);
      if (next !== this.draft) this.selected = next.tangles.length - 1;
      this.update(next, true);
    };
    $('ed-reset').onclick = () => this.sendNow({ type: 'reset' });
    $('ed-display').oninput = () => {
      const name = $('ed-name');
      if (!name.dataset.touched) name.value = nameFromDisplay(this.info, $('ed-display').value);
    };
    $('ed-name').oninput = () => { $('ed-name').dataset.touched = '1'; };
    const { max_display_chars: display, max_name_chars: name, max_description_chars: description } = this.info.format;
    Object.assign($('ed-display'), { maxLength: display });
    Object.assign($('ed-name'), { maxLength: name });
    Object.assign($('ed-description'), { maxLength: description });
    $('ed-save').onclick = () => this.save();
    this.render(true);
  }

  /** A new draft from a control: redraw what depends on it and send it (throttled). */
  update(draft, structural = false) {
    this.draft = draft;
    this.selected = Math.min(this.selected, draft.tangles.length - 1);
    this.render(structural);
    this.scheduleSend();
  }

  /** The placement, the tangle list and (when `structural`) the sliders of the selected tangle. */
  render(structural) {
    const { start, tangles } = this.draft;
    $('ed-relation').value = start.relation;
    $('ed-distance').value = start.distance;
    $('ed-distance-value').textContent = `${start.distance.toFixed(2)} m`;
    $('ed-add').disabled = tangles.length >= this.info.ranges.tangles[1];
    $('ed-tangles').replaceChildren(...tangles.map((t, k) => this.tangleRow(t, k)));
    for (const hand of HANDS) {
      const to = gripOf(this.draft, hand);
      $(`ed-grip-${hand}`).value = !to ? '' : to.attacker ? `attacker:${to.attacker}` : `defender:${to.defender}`;
    }
    $('ed-mode-pose').setAttribute('aria-pressed', String(this.mode === 'pose'));
    $('ed-mode-tune').setAttribute('aria-pressed', String(this.mode === 'tune'));
    $('ed-pose').hidden = this.mode !== 'pose';
    $('ed-coordinates').hidden = this.mode !== 'tune';
    this.renderPairs();
    if (structural) this.buildSliders();
    else this.refreshSliders();
  }

  tangleRow(tangle, index) {
    const li = document.createElement('li');
    li.className = index === this.selected ? 'selected' : '';
    li.dataset.index = index;
    const chains = Object.keys(this.info.chains);
    const pick = (value, role) => {
      const select = document.createElement('select');
      select.className = `ed-${role}`;
      select.title = role === 'attacker' ? 'attacker chain' : 'defender chain';
      select.append(...chains.map((c) => option(c, chainLabel(c))));
      select.value = value;
      select.onchange = () => {
        const [a, d] = role === 'attacker' ? [select.value, tangle.defender] : [tangle.attacker, select.value];
        const next = setTangleChains(this.info, this.draft, index, a, d);
        if (next === this.draft) {
          this.message(`${chainLabel(a)} × ${chainLabel(d)} is already tangled: each pair of chains appears once.`, 'error');
          select.value = value;
          return;
        }
        this.selected = index;
        this.update(next, true);
      };
      return select;
    };
    const summary = document.createElement('button');
    summary.type = 'button';
    summary.className = 'ghost pick';
    summary.title = 'edit this tangle';
    summary.textContent = `writhe target ${formatValue(tangle.writhe)}`;
    summary.onclick = () => { this.selected = index; this.render(true); this.scheduleSend(); };
    const remove = document.createElement('button');
    remove.type = 'button';
    remove.className = 'ghost small-button ed-remove';
    remove.textContent = '✕';
    remove.title = 'remove this tangle';
    remove.disabled = this.draft.tangles.length <= 1;
    remove.onclick = () => {
      if (this.selected >= index && this.selected > 0) this.selected -= 1;
      this.update(removeTangle(this.draft, index), true);
    };
    li.append(pick(tangle.attacker, 'attacker'), document.createTextNode('×'), pick(tangle.defender, 'defender'), remove, summary);
    return li;
  }

  buildSliders() {
    const tangle = this.draft.tangles[this.selected];
    $('ed-selected-name').textContent = `${chainLabel(tangle.attacker)} × ${chainLabel(tangle.defender)}`;
    this.sliders = sliderSpecs(this.info, tangle).map((spec) => {
      const wrap = document.createElement('div');
      wrap.className = 'ed-slider';
      const label = document.createElement('label');
      label.htmlFor = `ed-${spec.key}`;
      label.title = spec.hint;
      const value = document.createElement('output');
      value.id = `ed-${spec.key}-value`;
      const now = document.createElement('span');
      now.className = 'now';
      label.append(spec.label, now, value);
      const input = document.createElement('input');
      Object.assign(input, { id: `ed-${spec.key}`, type: 'range', min: spec.min, max: spec.max, step: spec.step });
      input.value = sliderValue(tangle, spec.key);
      input.oninput = () => this.update(setTangleValue(this.info, this.draft, this.selected, spec.key, input.value));
      wrap.append(label, input);
      return { spec, input, value, now };
    });
    $('ed-sliders').replaceChildren(...this.sliders.map((s) => s.input.parentElement));
    this.refreshSliders();
  }

  refreshSliders() {
    const tangle = this.draft.tangles[this.selected];
    for (const { spec, input, value } of this.sliders ?? []) {
      const v = sliderValue(tangle, spec.key);
      if (Number(input.value) !== v) input.value = v;
      value.textContent = formatValue(v);
    }
    this.refreshMeasured();
  }

  /** "now …" beside each slider: the coordinates the solved posture has reached. */
  refreshMeasured() {
    const entry = this.frame?.tangles?.[this.selected];
    const fresh = entry && this.frame.selected === this.selected;
    (this.sliders ?? []).forEach(({ now }, k) => {
      now.textContent = fresh ? `now ${formatValue(entry.current[k])}` : '';
    });
  }

  // ------------------------------------------------------------------ posing
  /** Pose by hand, or fine-tune with the sliders: entering the sliders after posing starts each
   *  tangle's targets where the posed bodies are, so nothing jumps. */
  setMode(mode) {
    if (mode === this.mode) return;
    this.drag?.cancelAll();
    this.mode = mode;
    const posedPairs = mode === 'tune' && this.frame?.posed ? this.frame.pairs : null;
    this.update(posedPairs ? targetsFromPairs(this.info, this.draft, posedPairs) : this.draft, true);
  }

  schedulePlace() {
    if (this.placeTimer) return;
    this.placeTimer = setTimeout(() => {
      this.placeTimer = null;
      this.sendNow(placeMessage(this.info, { x: $('ed-place-x').value, y: $('ed-place-y').value, yaw: $('ed-place-yaw').value }));
    }, SEND_INTERVAL_MS);
  }

  /** The attacker's placement sliders follow the bodies, except the one being moved. */
  refreshPlacement() {
    if (!this.frame) return;
    const placed = placementOf(this.frame.qValues, this.frame.qValues.length / 2);
    for (const key of ['x', 'y', 'yaw']) {
      const input = $(`ed-place-${key}`);
      if (document.activeElement !== input && !this.placeTimer) input.value = placed[key];
      $(`ed-place-${key}-value`).textContent = key === 'yaw' ? `${Math.round((placed.yaw * 180) / Math.PI)}°` : `${placed[key].toFixed(2)} m`;
    }
  }

  /** The table of every chain pair's writhe (title: all four coordinates); a click picks it as a tangle. */
  renderPairs() {
    const pairs = this.frame?.pairs;
    const table = $('ed-pairs');
    if (!pairs) return;
    if (!table.rows.length) {
      const head = table.insertRow();
      head.append(document.createElement('th'), ...pairs.chains.map((c) => th(chainLabel(c))));
      for (const attacker of pairs.chains) {
        const row = table.insertRow();
        row.append(th(chainLabel(attacker)));
        for (const defender of pairs.chains) {
          const cell = row.insertCell();
          Object.assign(cell.dataset, { attacker, defender });
          cell.onclick = () => {
            const next = togglePair(this.info, this.draft, attacker, defender, this.frame.pairs);
            if (next === this.draft) {
              this.message('A move has 1 to 6 tangles: add another before removing this one, or remove one first.', 'error');
              return;
            }
            this.selected = Math.min(this.selected, next.tangles.length - 1);
            this.update(next, true);
          };
        }
      }
    }
    pairTable(this.info, this.draft, pairs).forEach(({ cells }, i) => {
      cells.forEach((c, j) => {
        const cell = table.rows[i + 1].cells[j + 1];
        cell.textContent = formatValue(c.w);
        cell.className = `${c.tangled ? 'tangled' : ''} ${c.picked ? 'picked' : ''}`.trim();
        cell.title = `${chainLabel(pairs.chains[i])} × ${chainLabel(c.defender)}: writhe ${formatValue(c.w)}, center `
          + `${formatValue(c.c1)} / ${formatValue(c.c2)}, density ${formatValue(c.d)}${c.picked ? ' (a tangle of the move)' : ''}`;
      });
    });
  }

  /** The draft's shape checks, passing or failing on the bodies now (frames carry their verdicts). */
  renderShape() {
    const results = this.frame?.shape ?? [];
    $('ed-shape-section').hidden = !results.length;
    $('ed-shape').replaceChildren(...results.map((r) => {
      return listItem(`${r.says}: ${r.measured} ${r.unit === 'deg' ? '°' : 'cm'} (needs ${r.needed})`, r.passed ? 'pass' : 'fail');
    }));
  }

  /** Client-space position of a point on a wrestler's segment (0 attacker, 1 defender), as drawn now. */
  screenPoint(wrestler, segment, fraction = 0.5) {
    const [start, end] = this.wrestlers[wrestler].segment(segment);
    const [x, y, z] = pointAlong(start, end, fraction);
    return this.stage.toClient({ x, y, z });
  }

  // ------------------------------------------------------------------ the live solve
  connect() {
    if (this.stopped) return;
    // Retried after any close but an idle one (CloseCode.IDLE frees the session's slot for others): that
    // one pauses the socket until the next touch of a control (scheduleSend).
    this.socket = new ReconnectingSocket({
      url: websocketUrl(this.info.ws),
      finalCodes: new Set(),
      pauseCodes: new Set([CloseCode.IDLE]),
      onOpen: () => { this.socket.backoff.reset(); this.status('solving…'); this.sentSeq = -1; this.sendDraft(); },
      onMessage: (message) => this.receive(message),
      onStatus: ({ state, code }) => {
        if (state === 'paused') this.status('paused while idle: move a control to go on');
        else if (state === 'retrying') {
          this.status(code === CloseCode.TRY_AGAIN ? 'the server is full: retrying…' : 'connection lost: retrying…');
        }
      },
    });
    this.socket.start();
  }

  receive(message) {
    if (message.type === 'editor_frame') this.onFrame(message);
    else if (message.type === 'error' && message.code === 'rate_limited') {
      // The newest draft may be the one dropped: send it again shortly.
      this.sentSeq = -1;
      setTimeout(() => this.sendDraft(), 4 * SEND_INTERVAL_MS);
    } else if (message.type === 'error') this.message(`The server refused the draft: ${message.message}`, 'error');
  }

  onFrame(message) {
    const segments = float32s(message.segments);
    const half = segments.length / 2;
    this.wrestlers[0].setPose(segments.subarray(0, half));
    this.wrestlers[1].setPose(segments.subarray(half));
    const { rows, cols } = message.matrix;
    this.frame = { ...message, qValues: float32s(message.q),
      matrix: { rows, cols, values: float32s(message.matrix.values), target: float32s(message.matrix.target) } };
    this.frames += 1;
    if (!this.framed) {
      this.framed = true;
      const root = (w) => { const [a] = w.segment(0); return { x: a[0], y: a[1] }; };
      this.stage.lookFrom(root(this.wrestlers[0]), root(this.wrestlers[1]));
    }
    this.heatmapDirty = true;
    this.refreshMeasured();
    const current = $('ed-tangles').querySelectorAll('.pick');
    message.tangles.forEach((t, k) => {
      if (!current[k]) return;
      current[k].textContent = message.mode === 'pose' ? `writhe now ${formatValue(t.current[0])}`
        : `writhe ${formatValue(t.current[0])} of ${formatValue(t.target[0])}`;
    });
    this.renderPairs();
    this.renderShape();
    this.refreshPlacement();
    this.status(statusText(message, this.info), message.settled);
  }

  /** Once per display frame: redraw the heat map after a new frame; true when the 3D scene needs drawing. */
  paint() {
    this.drag?.flush(performance.now());
    const fresh = this.heatmapDirty && this.frame;
    if (fresh) {
      this.heatmapDirty = false;
      drawHeatmap($('ed-heatmap'), this.frame.matrix, this.info.ranges.sigma);
    }
    const first = !this.painted;
    this.painted = true;
    return Boolean(fresh || first);
  }

  scheduleSend() {
    this.seq += 1;
    if (this.socket?.paused) this.socket.start(); // back from an idle close: its onOpen sends the newest draft
    if (this.sendTimer) return;
    const wait = Math.max(0, SEND_INTERVAL_MS - (performance.now() - this.lastSent));
    this.sendTimer = setTimeout(() => { this.sendTimer = null; this.sendDraft(); }, wait);
  }

  sendDraft() {
    if (this.seq === this.sentSeq) return;
    if (this.sendNow(draftMessage(this.seq, this.draft, this.selected, this.mode))) {
      this.sentSeq = this.seq;
      this.lastSent = performance.now();
    }
  }

  sendNow(message) {
    return this.socket?.sendNow(message) ?? false;
  }

  status(text, settled = false) {
    const el = $('ed-status');
    el.textContent = text;
    el.classList.toggle('settled', settled);
  }

  // ------------------------------------------------------------------ save and rebuild
  async save() {
    if (this.saving) return;
    const displayName = $('ed-display').value;
    const name = $('ed-name').value.trim() || nameFromDisplay(this.info, displayName);
    const problem = displayProblem(this.info, displayName) ?? nameProblem(this.info, name, this.builtin);
    if (problem) {
      this.message(problem, 'error');
      return;
    }
    this.saving = true;
    $('ed-save').disabled = true;
    try {
      // Once posed, the move is the posture: the bodies as they are now (after any fine-tuning).
      const posture = this.frame?.posed ? this.frame.posture : null;
      const request = saveRequest(this.info, this.draft, { name, displayName, description: $('ed-description').value,
        replace: $('ed-replace').checked }, posture);
      const saved = await saveMove(request);
      this.savedName = saved.move.display_name;
      this.savedMove = saved.move.name;
      this.message(`Saved “${this.savedName}” (${saved.move.name}). Rebuilding the FSM…`, 'info');
      this.refreshLibrary();
      await this.rebuild(`“${this.savedName}” is now offered in new matches.`,
        { label: 'Play it against a bot', onClick: () => this.play(this.savedMove) });
    } catch (error) {
      this.message(saveErrorText(error, name), 'error');
    } finally {
      this.saving = false;
      $('ed-save').disabled = false;
    }
  }

  /** Starts the rebuild (waiting for a running one first: it would not include this change) and follows
   *  it; on success says `doneText` (with an optional action button). */
  async rebuild(doneText, action = null) {
    for (;;) {
      try {
        const { job } = await startRebuild();
        const done = await this.follow(job);
        if (done.state === 'succeeded') this.message(doneText, 'ok', action);
        return;
      } catch (error) {
        if (error.code !== 'rebuild_running' || !error.detail?.job) throw error;
        this.message('Another FSM rebuild is running; this one starts when it is done…', 'info');
        await this.follow(error.detail.job);
      }
    }
  }

  // ------------------------------------------------------------------ the user's saved moves
  /** Lists the user moves, each with Edit (load it into the draft) and Delete (then rebuild). */
  async refreshLibrary() {
    let moves;
    try {
      ({ moves } = await userMoves());
    } catch (error) {
      $('ed-library').replaceChildren(listItem(`The saved moves cannot be listed: ${error.message}`, 'small muted'));
      return;
    }
    if (this.stopped) return;
    const rows = moves.map((move) => {
      const li = document.createElement('li');
      li.dataset.name = move.name;
      const name = document.createElement('span');
      name.className = 'name small';
      name.textContent = `${move.display_name} `;
      const file = document.createElement('span');
      file.className = 'muted';
      file.textContent = `(${move.name})`;
      name.append(file);
      li.append(name, button('Edit', () => this.edit(move), 'ghost small-button', 'load it into the editor (saving then overwrites it)'),
        this.deleteButton(move));
      return li;
    });
    $('ed-library').replaceChildren(...(rows.length ? rows : [listItem('None yet: save a hold and it shows up here.', 'small muted')]));
  }

  edit(move) {
    this.selected = 0;
    this.drag?.cancelAll();
    if (move.designed_posture) this.mode = 'pose';
    this.update(draftFromMove(move), true);
    if (move.designed_posture) {
      // The posed bodies come back too: the draft first (the server needs one), then the posture.
      clearTimeout(this.sendTimer);
      this.sendTimer = null;
      this.sendDraft();
      this.sendNow({ type: 'load_posture', posture: move.designed_posture });
    }
    $('ed-display').value = move.display_name;
    $('ed-name').value = move.name;
    $('ed-name').dataset.touched = '1';
    $('ed-description').value = move.description ?? '';
    $('ed-replace').checked = true;
    this.message(`Editing “${move.display_name}”: saving overwrites it.`, 'info');
  }

  /** Delete asks once more on the button itself (no browser dialog), then deletes and rebuilds. */
  deleteButton(move) {
    const b = button('Delete', async () => {
      if (!b.dataset.armed) {
        b.dataset.armed = '1';
        b.textContent = 'Really delete?';
        setTimeout(() => { delete b.dataset.armed; b.textContent = 'Delete'; }, 4000);
        return;
      }
      b.disabled = true;
      try {
        await deleteMove(move.name);
        this.refreshLibrary();
        this.message(`Deleted “${move.display_name}”. Rebuilding the FSM…`, 'info');
        await this.rebuild(`“${move.display_name}” is no longer offered in new matches.`);
      } catch (error) {
        this.message(`“${move.display_name}” was not deleted: ${error.message}`, 'error');
        b.disabled = false;
      }
    }, 'ghost small-button ed-delete', 'remove it from the library and the FSM');
    return b;
  }

  /** Shows a job's progress and log until it is over; the finished job. */
  async follow(job) {
    $('ed-rebuild').hidden = false;
    for (;;) {
      $('ed-progress').style.width = `${Math.round(100 * job.progress)}%`;
      const log = $('ed-log');
      log.textContent = job.log.join('\n');
      log.scrollTop = log.scrollHeight;
      if (job.state !== 'running') {
        if (job.state === 'failed') this.message(rebuildText(job), 'error');
        return job;
      }
      $('ed-progress').title = rebuildText(job);
      await new Promise((resolve) => { setTimeout(resolve, POLL_MS); });
      if (this.stopped) return job;
      job = (await rebuildJob(job.id)).job;
    }
  }

  /** The message line under the save button; `tone` error | info | ok, with an optional action button. */
  message(text, tone = 'info', action = null) {
    const el = $('ed-message');
    el.hidden = !text;
    el.className = `ed-message small ${tone === 'error' ? '' : tone}`;
    el.replaceChildren(text);
    if (action) {
      const b = button(action.label, action.onClick, 'small-button');
      b.style.marginLeft = '0.5rem';
      el.append(b);
    }
  }

  dispose() {
    this.stopped = true;
    clearTimeout(this.sendTimer);
    clearTimeout(this.placeTimer);
    this.drag?.dispose();
    this.socket?.stop();
    this.wrestlers?.forEach((w) => w.dispose());
    this.stage.dispose();
    this.root.hidden = true;
    $('ed-message').hidden = true;
    $('ed-rebuild').hidden = true;
  }
}

function th(text) {
  const cell = document.createElement('th');
  cell.textContent = text;
  return cell;
}

function option(value, text) {
  const o = document.createElement('option');
  o.value = value;
  o.textContent = text;
  return o;
}

// The posture editor page ("/?editor=1"), the paper's Fig. 4: pick the attacker and defender chains to
// tangle, move the writhe / center / density sliders, and watch the server's attacker QP solve it live
// (WS /ws/editor streams both poses, every tangle's coordinates and the selected tangle's writhe matrix).
// Save stores the draft as a user move (POST /api/editor/moves), then rebuilds the FSM with its
// progress shown; once it succeeds the move is offered in new matches. Nothing here simulates.

import { deleteMove, getEditorInfo, getSkeleton, rebuildJob, saveMove, startRebuild, userMoves } from './api.js';
import { CloseCode } from './close-codes.js';
import { button, listItem } from './dom.js';
import {
  addTangle, defaultDraft, displayProblem, draftFromMove, draftMessage, formatValue, nameFromDisplay, nameProblem, rebuildText,
  removeTangle, saveErrorText, saveRequest, setPlacement, setTangleChains, setTangleValue, sliderSpecs, sliderValue,
} from './editor-model.js';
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
    this.frame = { ...message, matrix: { rows, cols, values: float32s(message.matrix.values), target: float32s(message.matrix.target) } };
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
      if (current[k]) current[k].textContent = `writhe ${formatValue(t.current[0])} of ${formatValue(t.target[0])}`;
    });
    this.status(message.settled ? `settled · progress ${Math.round(100 * message.progress)} %`
      : `solving… ${Math.round(100 * message.progress)} % · ${message.solve_ms.toFixed(1)} ms/frame`, message.settled);
  }

  /** Once per display frame: redraw the heat map after a new frame; true when the 3D scene needs drawing. */
  paint() {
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
    if (this.sendNow(draftMessage(this.seq, this.draft, this.selected))) {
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
      const request = saveRequest(this.info, this.draft, { name, displayName, description: $('ed-description').value,
        replace: $('ed-replace').checked });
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
    this.update(draftFromMove(move), true);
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
    this.socket?.stop();
    this.wrestlers?.forEach((w) => w.dispose());
    this.stage.dispose();
    this.root.hidden = true;
    $('ed-message').hidden = true;
    $('ed-rebuild').hidden = true;
  }
}

function option(value, text) {
  const o = document.createElement('option');
  o.value = value;
  o.textContent = text;
  return o;
}

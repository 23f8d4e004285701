// Paints the HUD over the 3D view from hud-model.js's plain views: role, phase, score, round timer,
// the current attack and its progress, the move icons, ping and tick rates, banners and toasts.
// It decides nothing itself; buttons only call back.

import { MoveBar } from './move-icons.js';

const $ = (id) => document.getElementById(id);

const BANNER_MS = 2200;
const TOAST_MS = 2800;

export class Hud {
  /**
   * Made when the match view opens (its connection notices are needed before any welcome); the move
   * catalogue follows with `setCatalogue`.
   * @param {{onPick, onReady, onRematch, onIk, onHelp, onLeave, onCamera}} options
   */
  constructor({ onPick, onReady, onRematch, onIk, onHelp, onLeave, onCamera }) {
    this.el = {
      role: $('hud-role'), phase: $('hud-phase'), names: [$('hud-name-0'), $('hud-name-1')], score: $('hud-score'),
      round: $('hud-round'), timer: $('hud-timer'), link: $('hud-link'), ping: $('hud-ping'), tick: $('hud-tick'),
      snap: $('hud-snap'), attack: $('hud-attack'), attackName: $('hud-attack-name'), attackPct: $('hud-attack-pct'),
      progress: $('hud-progress'), lockMark: $('hud-lock-mark'), lock: $('hud-lock'), ready: $('hud-ready'),
      rematch: $('hud-rematch'), ik: $('hud-ik'), hint: $('hud-hint'), banner: $('banner'), toast: $('toast'),
      connection: $('connection'), tangles: $('hud-tangles'),
    };
    this.moveBar = new MoveBar($('hud-moves'), { catalogue: new Map(), colors: null, onPick });
    this.timers = {};
    this.handlers = [
      [this.el.ready, onReady], [this.el.rematch, onRematch], [this.el.ik, onIk], [$('hud-help'), onHelp],
      [$('hud-leave'), onLeave], [$('hud-camera'), onCamera],
    ];
    for (const [button, fn] of this.handlers) button.onclick = fn;
    this.clear();
  }

  /** Back to the empty HUD of a match view that has not heard from the server yet. */
  clear() {
    const { el } = this;
    setText(el.role, '—');
    el.role.className = 'role-chip';
    setText(el.phase, 'Connecting…');
    el.names.forEach((name) => { setText(name, '—'); name.classList.remove('you'); name.style.color = ''; });
    setText(el.score, '0 – 0');
    setText(el.round, 'Round –');
    setText(el.timer, '–:––');
    for (const key of ['attack', 'ready', 'rematch', 'ik', 'banner', 'toast', 'connection']) el[key].hidden = true;
    this.moveBar.show([]);
    this.net({ up: false, rttMs: null, tickHz: null, snapHz: null });
  }

  setCatalogue(catalogue, colors) {
    this.moveBar.setCatalogue(catalogue, colors);
  }

  /** Seat colours of the scoreboard names follow the roles: whoever attacks is yellow. */
  update(view, { seat, attacker }) {
    const { el } = this;
    setText(el.role, view.role.text);
    el.role.className = `role-chip ${view.role.kind}`;
    setText(el.phase, view.phase);
    view.names.forEach((name, s) => {
      setText(el.names[s], name);
      el.names[s].classList.toggle('you', s === seat);
      el.names[s].style.color = attacker === null || attacker === undefined ? '' : (s === attacker ? 'var(--yellow)' : 'var(--purple-light)');
    });
    setText(el.score, view.score);
    setText(el.round, view.round);
    setText(el.timer, view.timer);
    el.timer.classList.toggle('low', view.timerLow);
    el.attack.hidden = !view.attack;
    if (view.attack) {
      setText(el.attackName, view.attack.name);
      setText(el.attackPct, `${Math.round(view.attack.progress * 100)} %`);
      el.progress.style.width = `${view.attack.progress * 100}%`;
      el.lockMark.style.left = `${view.attack.lockAt * 100}%`;
      el.lock.style.width = `${view.attack.lock * 100}%`;
      this.tangles(view.attack.tangles);
    }
    this.moveBar.show(view.moves.names, view.moves.label);
    el.ready.hidden = !view.ready;
    el.rematch.hidden = !view.rematch;
    el.ik.hidden = !view.ik.show;
    setText(el.ik, `IK mode: ${view.ik.on ? 'on' : 'off'}`);
    el.ik.classList.toggle('on', view.ik.on);
  }

  /** The tangles the attacker tracks (topology coordinates): writhe now → target, per chain pair. */
  tangles(rows) {
    const text = rows.map((r) => `${r.label}  ${r.writhe.toFixed(2)} → ${r.target.toFixed(2)}`).join('\n');
    setText(this.el.tangles, text);
  }

  /** The link panel: round trip, the server's achieved tick rate, the snapshots received per second. */
  net({ up, rttMs, tickHz, snapHz }) {
    this.el.link.className = `dot ${up ? 'up' : 'down'}`;
    setText(this.el.ping, rttMs === null ? '– ms' : `${Math.round(rttMs)} ms`);
    setText(this.el.tick, tickHz ? `${Math.round(tickHz)} Hz` : '– Hz');
    setText(this.el.snap, snapHz ? `${Math.round(snapHz)} Hz` : '– Hz');
  }

  hint(text) {
    setText(this.el.hint, text);
  }

  banner({ text, sub = '', tone = 'neutral' }) {
    const b = this.el.banner;
    b.className = `banner ${tone}`;
    b.replaceChildren(text);
    if (sub) {
      const small = document.createElement('span');
      small.className = 'sub';
      small.textContent = sub;
      b.append(small);
    }
    this.flash(b, 'banner', BANNER_MS);
  }

  toast(text) {
    setText(this.el.toast, text);
    this.flash(this.el.toast, 'toast', TOAST_MS);
  }

  flash(element, key, ms) {
    element.hidden = false;
    // Restart the CSS pop animation for a banner that replaces a visible one.
    element.style.animation = 'none';
    void element.offsetWidth;
    element.style.animation = '';
    clearTimeout(this.timers[key]);
    this.timers[key] = setTimeout(() => { element.hidden = true; }, ms);
  }

  /** The full-screen connection notice; `text` null hides it. `actions`: [{label, onClick, primary}]. */
  connection(text, actions = []) {
    const c = this.el.connection;
    c.hidden = text === null;
    if (text === null) return;
    const p = document.createElement('p');
    p.textContent = text;
    const row = document.createElement('div');
    row.className = 'hud-actions';
    for (const { label, onClick, primary } of actions) {
      const button = document.createElement('button');
      button.type = 'button';
      button.textContent = label;
      if (primary) button.className = 'primary';
      button.onclick = onClick;
      row.append(button);
    }
    c.replaceChildren(p, row);
  }

  dispose() {
    for (const [button] of this.handlers) button.onclick = null;
    for (const id of Object.values(this.timers)) clearTimeout(id);
    this.clear();
  }
}

/** textContent only when it changed: the HUD repaints every frame, the DOM should not. */
function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}

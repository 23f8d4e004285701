// Keys: walking and turning (held, sent only when the combination changes, since the server keeps a
// walk intent until the next one), number keys for the offered moves, I for IK mode, H for help.
// event.code names physical keys, so WASD sits in the same place on AZERTY and QWERTZ keyboards.

const WALK_KEYS = {
  KeyW: [1, 0, 0], ArrowUp: [1, 0, 0],
  KeyS: [-1, 0, 0], ArrowDown: [-1, 0, 0],
  KeyA: [0, 1, 0], KeyD: [0, -1, 0],
  KeyQ: [0, 0, 1], ArrowLeft: [0, 0, 1],
  KeyE: [0, 0, -1], ArrowRight: [0, 0, -1],
};

/** The walk intent [forward m/s, left m/s, turn rad/s] for a set of held key codes. */
export function walkFromKeys(held, { speed, turnRate }) {
  const sum = [0, 0, 0];
  for (const code of held) {
    const axes = WALK_KEYS[code];
    if (axes) for (let k = 0; k < 3; k += 1) sum[k] += axes[k];
  }
  const clamp = (v) => Math.max(-1, Math.min(1, v));
  const [f, l, t] = sum.map(clamp);
  // Diagonal walking is no faster than straight walking.
  const norm = Math.hypot(f, l) > 1 ? Math.SQRT1_2 : 1;
  return [f * speed * norm, l * speed * norm, t * turnRate];
}

/** 1–9 from the top row or the keypad, else null. */
export function digitOf(code) {
  const match = /^(?:Digit|Numpad)([1-9])$/.exec(code);
  return match ? Number(match[1]) : null;
}

export class Keyboard {
  /**
   * @param {{speed?: number, turnRate?: number, onWalk?: (f, l, t) => void, onDigit?: (n) => void,
   *          onIk?: () => void, onHelp: () => void, onCamera?: () => void}} options  a spectator
   *          passes only onHelp and onCamera (C: reset the camera)
   */
  constructor(options) {
    this.options = options;
    this.held = new Set();
    this.walk = [0, 0, 0];
    this.listeners = [
      ['keydown', (e) => this.down(e)],
      ['keyup', (e) => this.up(e)],
      ['blur', () => this.releaseAll()], // keys released while the window is away never send keyup
    ];
    for (const [type, fn] of this.listeners) window.addEventListener(type, fn);
  }

  down(event) {
    if (event.target instanceof HTMLInputElement || event.ctrlKey || event.metaKey || event.altKey) return;
    if (document.querySelector('dialog[open]')) return; // the help is up: keys belong to it
    const { code } = event;
    if (code in WALK_KEYS && this.options.onWalk) {
      event.preventDefault(); // arrows must not scroll
      this.held.add(code);
      this.update();
      return;
    }
    if (event.repeat) return;
    const digit = digitOf(code);
    if (digit !== null) this.options.onDigit?.(digit);
    else if (code === 'KeyI') this.options.onIk?.();
    else if (code === 'KeyH' || event.key === '?') this.options.onHelp();
    else if (code === 'KeyC') this.options.onCamera?.();
  }

  up(event) {
    if (this.held.delete(event.code)) this.update();
  }

  releaseAll() {
    this.held.clear();
    this.update();
  }

  update() {
    if (!this.options.onWalk) return;
    const walk = walkFromKeys(this.held, this.options);
    if (walk.every((v, k) => v === this.walk[k])) return;
    this.walk = walk;
    this.options.onWalk(...walk);
  }

  dispose() {
    for (const [type, fn] of this.listeners) window.removeEventListener(type, fn);
  }
}

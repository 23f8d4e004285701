// The virtual stick of touch screens: one thumb walks and turns, as W/S and Q/E do on a keyboard.
// Pushed up the wrestler walks forward, down backward; pushed sideways it turns that way (right:
// clockwise, seen from above). The walk intent goes to the server only when it changes by a step,
// since the server keeps a walk until the next one (as keyboard.js does).

/** Below this share of the stick's radius a push counts as none (a resting thumb wobbles). */
export const DEAD_ZONE = 0.18;
/** Intents are rounded to this share of the top speed, so a thumb's jitter sends nothing new. */
export const STEP = 0.125;

/**
 * Where the stick is pushed, from the thumb's offset (`dx` right, `dy` down, CSS pixels) to the
 * stick's centre and the stick's `radius`: `{x, y}` with x right and y up, each in [-1, 1], the
 * length at most 1; 0 inside the dead zone, then rising from 0 so there is no jump at its edge.
 */
export function stickVector(dx, dy, radius, deadZone = DEAD_ZONE) {
  const length = Math.hypot(dx, dy) / radius;
  if (!(length > deadZone) || !Number.isFinite(length)) return { x: 0, y: 0 };
  const pushed = Math.min(1, (length - deadZone) / (1 - deadZone));
  const scale = pushed / length / radius;
  return { x: dx * scale, y: -dy * scale };
}

/**
 * The walk intent [forward m/s, left m/s, turn rad/s] for a stick pushed to `{x, y}`: y walks,
 * x turns (a push to the right turns clockwise: a negative turn). Each axis is rounded to `step` of
 * its top value (`speed`, `turnRate`), and no component is ever -0.
 */
export function walkFromStick({ x, y }, { speed, turnRate }, step = STEP) {
  const snap = (v) => Math.round(Math.max(-1, Math.min(1, v)) / step) * step + 0; // + 0: no -0
  return [snap(y) * speed + 0, 0, -snap(x) * turnRate + 0];
}

/** The stick on screen: `element` holds a `.stick-knob`; `onWalk(f, l, t)` as the keyboard's. */
export class Stick {
  /** @param {HTMLElement} element  @param {{speed: number, turnRate: number, onWalk: Function}} options */
  constructor(element, options) {
    Object.assign(this, { element, options });
    this.knob = element.querySelector('.stick-knob');
    this.pointer = null; // the one finger that holds the stick
    this.walk = [0, 0, 0];
    this.listeners = [
      ['pointerdown', (e) => this.down(e)],
      ['pointermove', (e) => this.move(e)],
      ['pointerup', (e) => this.up(e)],
      ['pointercancel', (e) => this.up(e)],
      ['lostpointercapture', (e) => this.up(e)],
    ];
    for (const [type, fn] of this.listeners) element.addEventListener(type, fn);
    element.hidden = false;
  }

  down(event) {
    if (this.pointer !== null) return;
    event.preventDefault();
    this.pointer = event.pointerId;
    this.element.setPointerCapture?.(event.pointerId);
    this.element.classList.add('held');
    this.move(event);
  }

  move(event) {
    if (event.pointerId !== this.pointer) return;
    const box = this.element.getBoundingClientRect();
    const radius = box.width / 2;
    const dx = event.clientX - (box.left + radius);
    const dy = event.clientY - (box.top + box.height / 2);
    const push = stickVector(dx, dy, radius);
    this.place(push, radius);
    this.send(walkFromStick(push, this.options));
  }

  up(event) {
    if (event.pointerId !== this.pointer) return;
    this.releaseAll();
  }

  /** Let go: the knob back in the middle, the wrestler stands (also when the connection drops). */
  releaseAll() {
    this.pointer = null;
    this.element.classList.remove('held');
    this.place({ x: 0, y: 0 }, 0);
    this.send([0, 0, 0]);
  }

  place({ x, y }, radius) {
    if (this.knob) this.knob.style.transform = `translate(${x * radius * 0.6}px, ${-y * radius * 0.6}px)`;
  }

  send(walk) {
    if (walk.every((v, k) => v === this.walk[k])) return;
    this.walk = walk;
    this.options.onWalk(...walk);
  }

  dispose() {
    for (const [type, fn] of this.listeners) this.element.removeEventListener(type, fn);
    this.element.hidden = true;
  }
}

/** True on a device whose main pointer is a finger (phones, tablets): the stick and touch hints show. */
export function touchFirst() {
  return typeof matchMedia === 'function' && matchMedia('(pointer: coarse)').matches;
}

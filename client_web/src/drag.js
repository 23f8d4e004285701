// Segment dragging (the paper's §5: the player pulls body segments with a pointing device). A pointer
// that lands on your own wrestler grabs the point under it; while it moves, the target is where the
// pointer ray meets the camera-facing plane through the grabbed point, so the segment follows the
// pointer at the depth it was picked. Only the target point goes to the server, never a pose.
// Each pointer is its own drag (mouse, pen, or up to `maxDrags` fingers); a pointer that misses
// your wrestler is left to the orbit controls.

import { Raycaster, Vector2, Vector3 } from 'three';
import { rayPlane } from './geometry.js';

/** At most this many drag_move messages per drag and second (default): the match's rate limit is ~120/s. */
const SEND_HZ = 30;

export class DragController {
  /**
   * @param {import('./stage.js').Stage} stage
   * @param {{
   *   target: () => WrestlerMesh | WrestlerMesh[] | null,  the draggable wrestler (yours), or several
   *     (the posture editor poses both: the nearest hit wins, and onStart is told which)
   *   bounds: {halfExtent: number, floor: number, ceiling: number},     where the server accepts targets
   *   maxDrags: number,
   *   onStart: (drag: number, segment: number, fraction: number, target: number[], mesh: WrestlerMesh) => void,
   *   onMove: (drag: number, target: number[]) => void,
   *   onEnd: (drag: number) => void,
   *   onHover: (segment: number | null) => void,
   *   sendHz?: number,  drag moves per drag and second (default SEND_HZ)
   * }} options
   * @typedef {import('./wrestler-mesh.js').WrestlerMesh} WrestlerMesh
   */
  constructor(stage, options) {
    this.stage = stage;
    this.options = options;
    this.raycaster = new Raycaster();
    this.drags = new Map(); // pointerId → {drag, segment, point, normal, pending, lastSentMs}
    this.hovered = null;
    const el = stage.container;
    this.listeners = [
      // Capture phase on the container runs before OrbitControls' own listener on the canvas,
      // so a grab can keep the camera still by not letting the event reach it.
      [el, 'pointerdown', (e) => this.down(e), { capture: true }],
      [el, 'pointermove', (e) => this.move(e), { capture: true }],
      [el, 'pointerup', (e) => this.up(e), { capture: true }],
      [el, 'pointercancel', (e) => this.up(e), { capture: true }],
      [el, 'pointerleave', () => this.hover(null)],
    ];
    for (const [target, type, fn, opts] of this.listeners) target.addEventListener(type, fn, opts);
  }

  get active() {
    return this.drags.size > 0;
  }

  /** The draggable segment under a client-space pointer position, or null. */
  pick(clientX, clientY) {
    const meshes = [this.options.target()].flat().filter((m) => m && m.visible);
    if (!meshes.length) return null;
    this.aim(clientX, clientY);
    const [hit] = this.raycaster.intersectObjects(meshes, false);
    return hit ?? null;
  }

  down(event) {
    if (event.button !== 0 && event.pointerType === 'mouse') return;
    if (this.drags.size >= this.options.maxDrags) return;
    const hit = this.pick(event.clientX, event.clientY);
    if (!hit) return;
    event.stopPropagation(); // the orbit controls must not also start rotating
    event.preventDefault();
    this.stage.canvas.setPointerCapture?.(event.pointerId);
    const used = new Set([...this.drags.values()].map((d) => d.drag));
    let drag = 0;
    while (used.has(drag)) drag += 1;
    const normal = this.stage.camera.getWorldDirection(new Vector3());
    const point = hit.point.clone();
    this.drags.set(event.pointerId, { drag, segment: hit.instanceId, mesh: hit.object, point, normal, pending: null, lastSentMs: 0 });
    this.stage.controls.enabled = false;
    this.options.onStart(drag, hit.instanceId, hit.fraction, this.clamp(point), hit.object);
  }

  move(event) {
    const state = this.drags.get(event.pointerId);
    if (!state) {
      if (event.pointerType === 'mouse' && !this.active) this.hover(this.pick(event.clientX, event.clientY));
      return;
    }
    event.stopPropagation();
    const target = this.targetFor(event.clientX, event.clientY, state);
    if (target) {
      state.pending = target;
      this.flush(performance.now());
    }
  }

  up(event) {
    const state = this.drags.get(event.pointerId);
    if (!state) return;
    event.stopPropagation();
    this.finish(event.pointerId, state);
  }

  /** Ends one drag; `silent` when the server has already ended it (nothing to send). */
  finish(pointerId, state, silent = false) {
    if (!silent && state.pending) this.options.onMove(state.drag, state.pending);
    this.drags.delete(pointerId);
    if (this.stage.canvas.hasPointerCapture?.(pointerId)) this.stage.canvas.releasePointerCapture(pointerId);
    if (!silent) this.options.onEnd(state.drag);
    if (!this.active) this.stage.controls.enabled = true;
  }

  /** Ends every drag (`silent`: the server ended them already, at a phase change or a reconnect). */
  cancelAll({ silent = false } = {}) {
    for (const [pointerId, state] of [...this.drags]) this.finish(pointerId, state, silent);
  }

  /** Segment indices being dragged now. */
  segments() {
    return [...this.drags.values()].map((d) => d.segment);
  }

  /** Sends the newest target of each drag, at most SEND_HZ times a second; call it every frame too. */
  flush(nowMs) {
    for (const state of this.drags.values()) {
      if (!state.pending || nowMs - state.lastSentMs < 1000 / (this.options.sendHz ?? SEND_HZ)) continue;
      this.options.onMove(state.drag, state.pending);
      state.pending = null;
      state.lastSentMs = nowMs;
    }
  }

  /** Points the raycaster from the camera through a client-space pointer position; returns its ray. */
  aim(clientX, clientY) {
    const rect = this.stage.canvas.getBoundingClientRect();
    const ndc = new Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.stage.camera);
    return this.raycaster.ray;
  }

  targetFor(clientX, clientY, state) {
    const { origin, direction } = this.aim(clientX, clientY);
    const hit = rayPlane(origin.toArray(), direction.toArray(), state.point.toArray(), state.normal.toArray());
    return hit ? this.clamp(new Vector3(...hit)) : null;
  }

  /** Keeps a target inside the box the server accepts (anything outside would be refused). */
  clamp(point) {
    const { halfExtent, floor, ceiling } = this.options.bounds;
    const c = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
    return [c(point.x, -halfExtent, halfExtent), c(point.y, -halfExtent, halfExtent), c(point.z, floor, ceiling)];
  }

  hover(hit) {
    const segment = hit ? hit.instanceId : null;
    if (segment === this.hovered) return;
    this.hovered = segment;
    this.stage.canvas.style.cursor = segment === null ? '' : 'grab';
    this.options.onHover(segment);
  }

  dispose() {
    for (const [target, type, fn, opts] of this.listeners) target.removeEventListener(type, fn, opts);
  }
}

// The 3D stage: renderer, camera with orbit controls, lights, the mat. World axes are the server's
// (metres, z up, floor at z = 0), so streamed coordinates are used as they come; only the camera is
// told that z is up.

import {
  AmbientLight, CircleGeometry, Color, DirectionalLight, Fog, GridHelper, Group, HemisphereLight, Mesh,
  MeshBasicMaterial, MeshStandardMaterial, PCFShadowMap, PerspectiveCamera, PlaneGeometry, RingGeometry, Scene,
  Shape, ShapeGeometry, SRGBColorSpace, Vector3, WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { MAX_POLAR, MIN_POLAR } from './camera.js';

/** Half the side of the square the server keeps wrestlers and drag targets in (arena_half_extent_m). */
export const ARENA_HALF_EXTENT = 4.0;
const EYE_HEIGHT = 0.9; // the camera looks at chest height of a standing wrestler
const BACKGROUND = new Color(0x17151f);
/** Dynamic resolution: aim for frames between these durations (ms) by changing the pixel ratio. */
const SLOW_FRAME_MS = 45;
const FAST_FRAME_MS = 22;
const MIN_PIXEL_RATIO = 0.5;

export class Stage {
  /** @param {HTMLElement} container  the element the canvas fills (its size is followed) */
  constructor(container) {
    this.container = container;
    this.renderer = new WebGLRenderer({ antialias: true });
    this.maxPixelRatio = Math.min(window.devicePixelRatio, 2);
    this.renderer.setPixelRatio(this.maxPixelRatio);
    this.frameMs = null; // smoothed frame interval
    this.lastFrame = null;
    this.lastAdapt = 0;
    this.renderer.outputColorSpace = SRGBColorSpace;
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = PCFShadowMap;
    this.canvas = this.renderer.domElement;
    // The canvas handles touches itself (drags and orbiting); the browser must not scroll or zoom.
    this.canvas.style.touchAction = 'none';
    container.appendChild(this.canvas);

    this.scene = new Scene();
    this.scene.background = BACKGROUND;
    this.scene.fog = new Fog(BACKGROUND, 14, 30);

    this.camera = new PerspectiveCamera(45, 1, 0.05, 100);
    this.camera.up.set(0, 0, 1); // before OrbitControls reads it
    this.camera.position.set(0, -5.2, 2.4);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.target.set(0, 0, EYE_HEIGHT);
    this.controls.enableDamping = true;
    this.controls.minDistance = 1.5;
    this.controls.maxDistance = 14;
    this.controls.minPolarAngle = MIN_POLAR; // never straight down (a drag that misses a limb orbits)
    this.controls.maxPolarAngle = MAX_POLAR; // never under the mat
    this.controls.enablePan = false; // the camera follows the wrestlers instead
    this.controls.update();

    this.addLights();
    this.addMat();
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
    this.resize();
  }

  addLights() {
    this.scene.add(new HemisphereLight(0xdfe6ff, 0x2a2233, 1.1));
    this.scene.add(new AmbientLight(0xffffff, 0.25));
    const sun = new DirectionalLight(0xffffff, 2.2);
    sun.position.set(3, -4, 8);
    sun.castShadow = true;
    sun.shadow.mapSize.set(1024, 1024);
    const s = sun.shadow.camera;
    s.left = -ARENA_HALF_EXTENT; s.right = ARENA_HALF_EXTENT; s.top = ARENA_HALF_EXTENT; s.bottom = -ARENA_HALF_EXTENT;
    s.near = 1; s.far = 20;
    sun.shadow.bias = -0.0005;
    this.scene.add(sun);
  }

  /** A wrestling mat: the square arena, the competition circle and the centre circle (the pale ring,
   *  radius 0.5 m: the wrestlers start a round either side of it). */
  addMat() {
    const flat = (geometry, color, z) => {
      const mesh = new Mesh(geometry, new MeshStandardMaterial({ color, roughness: 0.9 }));
      mesh.position.z = z; // tiny steps in z keep coplanar layers from flickering
      mesh.receiveShadow = true;
      this.scene.add(mesh);
      return mesh;
    };
    const side = 2 * ARENA_HALF_EXTENT;
    flat(new PlaneGeometry(side + 1.2, side + 1.2), 0x2b3a67, 0);
    flat(new CircleGeometry(ARENA_HALF_EXTENT - 0.15, 96), 0xc9a227, 0.002);
    flat(new CircleGeometry(ARENA_HALF_EXTENT - 0.9, 96), 0x3b5bab, 0.004);
    flat(new RingGeometry(0.5, 0.53, 64), 0x9fb0dc, 0.006);
    const grid = new GridHelper(60, 60, 0x2a2838, 0x221f2d);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in xz; our floor is xy
    grid.position.z = -0.01;
    this.scene.add(grid);
  }

  add(object) {
    this.scene.add(object);
  }

  /** Slides the orbit centre (and the camera with it) toward `point`'s x, y: follows the wrestlers.
   *  `minDistance`: backs the camera off (along its view) until it is at least this far (framing). */
  follow(point, rate = 0.1, minDistance = 0) {
    const target = this.controls.target;
    const delta = new Vector3(point.x - target.x, point.y - target.y, 0).multiplyScalar(rate);
    target.add(delta);
    this.camera.position.add(delta);
    const offset = this.camera.position.clone().sub(target);
    const distance = offset.length();
    if (distance < minDistance && distance > 1e-6) {
      this.camera.position.copy(target).addScaledVector(offset, (distance + rate * (minDistance - distance)) / distance);
    }
  }

  /** The camera's polar angle (radians from the up axis: 0 looks straight down): for the tests. */
  polarAngle() {
    return this.controls.getPolarAngle();
  }

  /** Puts the camera behind-and-beside a wrestler standing at `from` and facing `toward`, looking at the
   *  point `share` of the way from one to the other (where `follow` then keeps it: no glide after). */
  lookFrom(from, toward, share = 0.5) {
    const dir = new Vector3(toward.x - from.x, toward.y - from.y, 0);
    if (dir.lengthSq() < 1e-6) dir.set(1, 0, 0);
    dir.normalize();
    const mid = new Vector3(from.x + share * (toward.x - from.x), from.y + share * (toward.y - from.y), EYE_HEIGHT);
    const sideways = new Vector3(-dir.y, dir.x, 0);
    // Without damping for this one update: an orbit still gliding from a drag is used up now, not
    // after the reset (it would turn the camera away again).
    const damping = this.controls.enableDamping;
    this.controls.enableDamping = false;
    this.controls.update();
    this.controls.target.copy(mid);
    this.camera.position.copy(mid).addScaledVector(dir, -3.4).addScaledVector(sideways, -2.9).setZ(2.4);
    this.controls.update();
    this.controls.enableDamping = damping;
    this.needsRender = true;
  }

  /** Client-space (CSS pixel) position of world point `p` ({x, y, z}) as the camera sees it now. */
  toClient(p) {
    const v = new Vector3(p.x, p.y, p.z).project(this.camera);
    const rect = this.canvas.getBoundingClientRect();
    return { x: rect.left + ((v.x + 1) / 2) * rect.width, y: rect.top + ((1 - v.y) / 2) * rect.height };
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.container;
    if (!w || !h) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.needsRender = true; // a resized canvas is blank until drawn again
  }

  /**
   * Runs `onFrame(nowMs)` then draws, once per display frame. `onDemand`: draw only when `onFrame`
   * returns true (something changed) or the camera moves — a still scene costs no GPU time (the
   * posture editor sits still while its draft is settled or the FSM rebuilds).
   */
  start(onFrame, { onDemand = false } = {}) {
    this.renderer.setAnimationLoop((now) => {
      if (!onDemand) this.adaptResolution(now);
      const changed = onFrame(now);
      const moved = this.controls.update();
      if (!onDemand || changed || moved || this.needsRender) {
        this.needsRender = false;
        this.renderer.render(this.scene, this.camera);
      }
    });
  }

  /**
   * A slow GPU (or a software renderer) gets fewer pixels rather than a choppy game: the pixel ratio
   * drops while frames are slow and climbs back when they are fast, re-judged once a second.
   */
  adaptResolution(now) {
    if (this.lastFrame !== null) {
      const dt = Math.min(1000, now - this.lastFrame);
      this.frameMs = this.frameMs === null ? dt : 0.9 * this.frameMs + 0.1 * dt;
    }
    this.lastFrame = now;
    if (this.frameMs === null || now - this.lastAdapt < 1000) return;
    this.lastAdapt = now;
    const ratio = this.renderer.getPixelRatio();
    let next = ratio;
    if (this.frameMs > SLOW_FRAME_MS) next = Math.max(MIN_PIXEL_RATIO, ratio * 0.75);
    else if (this.frameMs < FAST_FRAME_MS) next = Math.min(this.maxPixelRatio, ratio * 1.15);
    if (Math.abs(next - ratio) > 0.01) {
      this.renderer.setPixelRatio(next);
      this.resize();
    }
  }

  dispose() {
    this.renderer.setAnimationLoop(null);
    this.resizeObserver.disconnect();
    this.controls.dispose();
    this.renderer.dispose();
    this.renderer.forceContextLoss(); // browsers allow only a few live WebGL contexts per page
    this.canvas.remove();
  }
}

/** The attacker's yellow (shared/skeleton.json colours): the spot where an attacker would stand. */
const PLACEMENT_COLOR = 0xf2c230;
/** The label floats this high (m) over the spot, clear of the ring. */
const LABEL_HEIGHT = 0.25;

/**
 * "Stand here for this hold": a yellow ring on the floor with an arrow the way to face, and an HTML
 * label with the move's name (placement.js chooses the spot; the match view calls `show` per
 * snapshot and `update` per frame). `position` and `yaw` are kept for the browser tests.
 */
export class PlacementMarker {
  /** @param {Stage} stage */
  constructor(stage) {
    this.stage = stage;
    const material = new MeshBasicMaterial({ color: PLACEMENT_COLOR, transparent: true, opacity: 0.85, depthWrite: false });
    this.group = new Group();
    this.group.add(new Mesh(new RingGeometry(0.2, 0.25, 48), material));
    const arrow = new Shape();
    arrow.moveTo(0.42, 0);
    arrow.lineTo(0.28, 0.08);
    arrow.lineTo(0.28, -0.08);
    arrow.closePath();
    this.group.add(new Mesh(new ShapeGeometry(arrow), material));
    this.group.position.z = 0.014; // over the mat and your own blue ring
    this.group.visible = false;
    stage.add(this.group);
    this.label = document.createElement('div');
    this.label.className = 'placement-label';
    this.label.hidden = true;
    stage.container.appendChild(this.label);
    this.spot = null;
  }

  /** `spot`: {x, y, yaw, label} (placement.js) or null to hide. */
  show(spot) {
    this.spot = spot;
    this.group.visible = spot !== null;
    if (!spot) {
      this.label.hidden = true;
      return;
    }
    this.group.position.x = spot.x;
    this.group.position.y = spot.y;
    this.group.rotation.z = spot.yaw; // the arrow (+x in its own frame) points the way to face
    if (this.label.textContent !== spot.label) this.label.textContent = spot.label;
  }

  /** Keeps the label over the spot as the camera moves (hidden when the spot is behind the camera). */
  update() {
    if (!this.spot) return;
    const v = new Vector3(this.spot.x, this.spot.y, LABEL_HEIGHT).project(this.stage.camera);
    const { clientWidth: w, clientHeight: h } = this.stage.container;
    const visible = v.z < 1 && Math.abs(v.x) <= 1.1 && Math.abs(v.y) <= 1.1;
    this.label.hidden = !visible;
    if (visible) this.label.style.transform = `translate(${((v.x + 1) / 2) * w}px, ${((1 - v.y) / 2) * h}px) translate(-50%, -100%)`;
  }

  dispose() {
    this.label.remove();
    this.stage.scene.remove(this.group);
  }
}

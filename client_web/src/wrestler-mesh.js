// One wrestler = one InstancedMesh of capsules, one instance per skeleton segment, drawn straight
// from the segment endpoints the server streams.
//
// Capsules of different radius/length ratios cannot share one geometry under a plain instance
// matrix (a non-uniform scale would squash the end caps), so the shared geometry is a unit sphere
// split at its equator, and the vertex shader slides the upper half along the segment axis by a
// per-instance span. The instance matrix itself is a rotation and a *uniform* scale by the radius,
// so three.js' normal handling stays exact. Picking uses the exact ray–capsule test (geometry.js)
// instead of the mesh triangles, and still reports the hit's instanceId like any InstancedMesh.

import {
  BufferGeometry, Color, DynamicDrawUsage, Float32BufferAttribute, InstancedBufferAttribute,
  InstancedMesh, Matrix4, MeshDepthMaterial, MeshStandardMaterial, RGBADepthPacking, Vector3,
} from 'three';
import { fractionAlongSegment, rayCapsule } from './geometry.js';

/** Floats per segment in a pose: start xyz, end xyz (world metres, z up). */
export const FLOATS_PER_SEGMENT = 6;

/**
 * A unit sphere cut at its equator: `position` holds the sphere point with y replaced by `cap`
 * (0 lower half, 1 upper half), `sphereY` the true y. The shader adds sphereY back and the span to
 * the upper half; the triangle strip between the two equator rings becomes the cylinder.
 */
export function createCapsuleGeometry(radialSegments = 20, capRings = 6) {
  const positions = [];
  const normals = [];
  const sphereY = [];
  const ring = (latitude, cap) => {
    const y = Math.sin(latitude);
    const r = Math.cos(latitude);
    for (let k = 0; k <= radialSegments; k += 1) {
      const phi = (k / radialSegments) * Math.PI * 2;
      const x = r * Math.sin(phi);
      const z = r * Math.cos(phi);
      positions.push(x, cap, z);
      normals.push(x, y, z);
      sphereY.push(y);
    }
  };
  for (let i = 0; i <= capRings; i += 1) ring(-Math.PI / 2 + (i / capRings) * (Math.PI / 2), 0);
  for (let i = 0; i <= capRings; i += 1) ring((i / capRings) * (Math.PI / 2), 1);
  const rings = 2 * (capRings + 1);
  const stride = radialSegments + 1;
  const index = [];
  for (let j = 0; j < rings - 1; j += 1) {
    for (let k = 0; k < radialSegments; k += 1) {
      const a = j * stride + k;
      const b = a + stride;
      index.push(a, a + 1, b, b, a + 1, b + 1);
    }
  }
  const geometry = new BufferGeometry();
  geometry.setIndex(index);
  geometry.setAttribute('position', new Float32BufferAttribute(positions, 3));
  geometry.setAttribute('normal', new Float32BufferAttribute(normals, 3));
  geometry.setAttribute('sphereY', new Float32BufferAttribute(sphereY, 1));
  return geometry;
}

/** Adds the capsule stretch to a built-in material's vertex shader (lit and depth/shadow alike). */
function stretchIntoCapsules(material) {
  material.onBeforeCompile = (shader) => {
    shader.vertexShader = shader.vertexShader
      .replace('#include <common>', '#include <common>\nattribute float sphereY;\nattribute float instanceSpan;')
      .replace('#include <begin_vertex>',
        '#include <begin_vertex>\ntransformed.y = sphereY + position.y * instanceSpan;');
  };
  material.customProgramCacheKey = () => 'topowrestle-capsule';
  return material;
}

const _matrix = new Matrix4();
const _axis = new Vector3();
const _side = new Vector3();
const _front = new Vector3();
const _start = new Vector3();
const _color = new Color();

export class WrestlerMesh extends InstancedMesh {
  /**
   * @param {number[]} radii  capsule radius of each segment (metres), from skeleton.json
   * @param {string} color    CSS colour of the body
   */
  constructor(radii, color) {
    const material = stretchIntoCapsules(new MeshStandardMaterial({ color: 0xffffff, roughness: 0.55, metalness: 0.05 }));
    super(createCapsuleGeometry(), material, radii.length);
    this.radii = Float32Array.from(radii);
    this.span = new InstancedBufferAttribute(new Float32Array(radii.length), 1);
    this.span.setUsage(DynamicDrawUsage);
    this.geometry.setAttribute('instanceSpan', this.span);
    this.instanceMatrix.setUsage(DynamicDrawUsage);
    this.customDepthMaterial = stretchIntoCapsules(new MeshDepthMaterial({ depthPacking: RGBADepthPacking }));
    this.castShadow = true;
    this.receiveShadow = true;
    // The vertex shader moves vertices beyond what the CPU-side bounds know about.
    this.frustumCulled = false;
    this.pose = new Float32Array(radii.length * FLOATS_PER_SEGMENT);
    this.baseColor = new Color(color);
    this.highlights = new Map(); // segment index → Color
    this.highlightKey = '';
    this.visible = false; // until the first pose arrives
    this.repaint();
  }

  /** Body colour (attacker yellow / defender purple follow the roles). */
  setColor(color) {
    if (this.baseColor.equals(_color.set(color))) return;
    this.baseColor.set(color);
    this.repaint();
  }

  /** Tints segments (the dragged and the hovered ones): `tints` maps segment index → CSS colour. */
  setHighlights(tints) {
    const key = [...tints].map(([i, c]) => `${i}:${c}`).join(',');
    if (key === this.highlightKey) return;
    this.highlightKey = key;
    this.highlights = new Map([...tints].map(([i, c]) => [i, new Color(c)]));
    this.repaint();
  }

  repaint() {
    for (let i = 0; i < this.count; i += 1) this.setColorAt(i, this.highlights.get(i) ?? this.baseColor);
    this.instanceColor.needsUpdate = true;
  }

  /** Places every capsule from a pose: Float32Array of segments × (start xyz, end xyz). */
  setPose(pose) {
    this.pose.set(pose);
    for (let i = 0; i < this.count; i += 1) {
      const o = i * FLOATS_PER_SEGMENT;
      _start.set(pose[o], pose[o + 1], pose[o + 2]);
      _axis.set(pose[o + 3], pose[o + 4], pose[o + 5]).sub(_start);
      const length = _axis.length();
      if (length > 1e-9) _axis.divideScalar(length);
      else _axis.set(0, 0, 1);
      // Any unit vector perpendicular to the axis completes the frame (the capsule is round).
      _side.set(Math.abs(_axis.z) < 0.9 ? 0 : 1, 0, Math.abs(_axis.z) < 0.9 ? 1 : 0).cross(_axis).normalize();
      _front.crossVectors(_side, _axis); // right-handed, so triangle winding (culling) is kept
      const r = this.radii[i];
      // Columns: local x → side, local y → axis, local z → front, all scaled by r; origin = start.
      _matrix.set(
        _side.x * r, _axis.x * r, _front.x * r, _start.x,
        _side.y * r, _axis.y * r, _front.y * r, _start.y,
        _side.z * r, _axis.z * r, _front.z * r, _start.z,
        0, 0, 0, 1,
      );
      this.setMatrixAt(i, _matrix);
      this.span.array[i] = length / r;
    }
    this.instanceMatrix.needsUpdate = true;
    this.span.needsUpdate = true;
    this.visible = true;
  }

  /** Segment i's endpoints from the current pose, as [start, end] arrays. */
  segment(i) {
    const o = i * FLOATS_PER_SEGMENT;
    const p = this.pose;
    return [[p[o], p[o + 1], p[o + 2]], [p[o + 3], p[o + 4], p[o + 5]]];
  }

  /**
   * Raycaster hook: exact capsule hits, nearest first is sorted by the Raycaster. Each hit carries
   * `instanceId` (the segment index) and `fraction` (0 at the segment's start, 1 at its end).
   */
  raycast(raycaster, intersects) {
    if (!this.visible) return;
    const { origin, direction } = raycaster.ray;
    const o = [origin.x, origin.y, origin.z];
    const d = [direction.x, direction.y, direction.z];
    for (let i = 0; i < this.count; i += 1) {
      const [start, end] = this.segment(i);
      const t = rayCapsule(o, d, start, end, this.radii[i]);
      if (t === null || t < raycaster.near || t > raycaster.far) continue;
      const point = new Vector3().copy(direction).multiplyScalar(t).add(origin);
      intersects.push({
        distance: t, point, object: this, instanceId: i,
        fraction: fractionAlongSegment(start, end, [point.x, point.y, point.z]),
      });
    }
  }

  dispose() {
    this.geometry.dispose();
    this.material.dispose();
    this.customDepthMaterial.dispose();
    super.dispose();
  }
}

/**
 * The crowd stage: the bones of every agent drawn as one THREE.InstancedMesh (one instance per
 * bone of every agent) and their joints as one THREE.Points cloud: two draw calls for the whole
 * crowd (three with shadows), on a ground grid under an orbit camera.
 *
 * Per frame, render(t) poses each shown agent (Poser: FK into preallocated buffers) straight into
 * the points' position array and writes the bone matrices into the mesh's Float32Array,
 * allocating nothing; only the instances in use are uploaded. Everything is in file units; a
 * Z-up skeleton's whole group is turned to three.js's Y-up. Bones of agents not shown have
 * all-zero matrices and their joints sit far outside the view. Picking casts the mouse ray
 * against a sphere of the body radius around each agent's current root.
 *
 * Joints are plain square points rather than instanced spheres (or textured round sprites)
 * because a software renderer (headless Chromium's SwiftShader) pays for every instance and
 * every textured fragment: measured on this machine under load, instanced spheres doubled the
 * frame time of a 500-agent crowd, and round sprites cost about a quarter more than squares.
 * For the same reason bones can also be drawn as one LineSegments (boneStyle 'lines'): on
 * SwiftShader 9200 instances of even a single triangle cost ~140 ms a frame, 9200 line segments
 * ~30 ms (measured on this machine); the page picks lines when the WebGL renderer is a software
 * one, and solid instanced bones otherwise.
 *
 * With a character (setBodies, view/crowdBodies.ts) every agent can instead be drawn as its own
 * skinned copy of it (showBodies), posed from the same Poser call that places its points; the
 * points are still posed (picking and framing use them) but neither they nor the bones are drawn.
 */
import * as THREE from 'three';
import type { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { BACKGROUND, fitShadow, frameSphere, orbitInContainer, shadowGround, type ViewName } from './stage';
import type { Rig } from './rig';
import type { CrowdBodies } from './crowdBodies';
import { Poser, type PosedAgent } from './poser';

const SELECTED = new THREE.Color(0xffffff);
/** Where the joints of agents not shown sit: far outside any view. */
const FAR = -1e9;

/** The colour of agent i: hues spread by the golden ratio. */
export function agentColor(i: number): THREE.Color {
  return new THREE.Color().setHSL((i * 0.618034) % 1, 0.6, 0.58);
}

export interface FrameTiming {
  /** FK, blending and instance matrices of every agent, ms. */
  poseMs: number;
  /** renderer.render() call, ms (the GPU may finish later). */
  drawMs: number;
}

export class CrowdRenderer {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(45, 1, 0.1, 1000);
  readonly controls: OrbitControls;
  readonly poser: Poser;
  private group = new THREE.Group();
  private joints: THREE.Points;
  private bones: THREE.InstancedMesh;
  /** The bones as line segments: (N, S, 2, 3) endpoints. */
  private lines: THREE.LineSegments;
  private linePos: Float32Array;
  private style: 'mesh' | 'lines' = 'mesh';
  /** The character's copies, and whether they are drawn instead of the sticks. */
  private bodies: CrowdBodies | null = null;
  private bodiesOn = false;
  private light = new THREE.DirectionalLight(0xffffff, 2.0);
  private ground: THREE.Mesh;
  private grid: THREE.GridHelper | null = null;
  private agents: (PosedAgent | null)[];
  private selected: number | null = null;
  /** (N, P, 3) current world points of every agent, file units. */
  private points: Float32Array;
  private ray = new THREE.Ray();
  private inv = new THREE.Matrix4();
  private v = new THREE.Vector3();

  constructor(container: HTMLElement, private rig: Rig, readonly capacity: number) {
    this.poser = new Poser(rig.parents, rig.endSites, rig.upAxis, rig.frameTime);
    this.agents = new Array(capacity).fill(null);
    this.points = new Float32Array(capacity * rig.points * 3);
    this.renderer = new THREE.WebGLRenderer({ antialias: false });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.shadowMap.type = THREE.PCFShadowMap;
    container.appendChild(this.renderer.domElement);
    this.scene.background = new THREE.Color(BACKGROUND);
    this.scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x30343c, 1.3));
    this.scene.add(this.light, this.light.target);
    this.ground = shadowGround();
    this.scene.add(this.ground, this.group);
    this.group.rotation.set(rig.upAxis === 2 ? -Math.PI / 2 : 0, 0, 0);

    // Low-poly bones: a crowd of 500 spiders is ~23k bones and ~24k joints.
    const r = rig.size * 0.012;
    this.bones = new THREE.InstancedMesh(new THREE.CylinderGeometry(r, r, 1, 4, 1, true), new THREE.MeshLambertMaterial(),
      Math.max(1, capacity * rig.segments.length));
    this.bones.frustumCulled = false;
    this.bones.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    (this.bones.instanceMatrix.array as Float32Array).fill(0);
    this.bones.setColorAt(0, SELECTED); // creates instanceColor
    this.bones.count = 0;
    // The joints' positions ARE the poser's output buffer (N, P, 3): no copy per frame.
    this.points.fill(FAR);
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.BufferAttribute(this.points, 3).setUsage(THREE.DynamicDrawUsage));
    geo.setAttribute('color', new THREE.BufferAttribute(new Float32Array(capacity * rig.points * 3).fill(1), 3));
    geo.setDrawRange(0, 0);
    this.joints = new THREE.Points(geo, new THREE.PointsMaterial({ size: r * 4, sizeAttenuation: true, vertexColors: true }));
    this.joints.frustumCulled = false;
    const S = rig.segments.length;
    this.linePos = new Float32Array(capacity * S * 6).fill(FAR);
    const lgeo = new THREE.BufferGeometry();
    lgeo.setAttribute('position', new THREE.BufferAttribute(this.linePos, 3).setUsage(THREE.DynamicDrawUsage));
    lgeo.setAttribute('color', new THREE.BufferAttribute(new Float32Array(capacity * S * 6).fill(1), 3));
    lgeo.setDrawRange(0, 0);
    this.lines = new THREE.LineSegments(lgeo, new THREE.LineBasicMaterial({ vertexColors: true }));
    this.lines.frustumCulled = false;
    this.lines.visible = false;
    this.group.add(this.bones, this.lines, this.joints);
    this.controls = orbitInContainer(this.renderer, this.camera, container);
    this.frame(rig.size * 3);
  }

  /**
   * Fit grid, ground, shadow camera and view to a crowd disc of `radius` file units around the
   * origin. The camera looks from `view`: for 'perspective' from high above the disc's front
   * (an overview of the whole crowd, its agents apart on screen), else from that preset.
   */
  frame(radius: number, view: ViewName = 'perspective'): void {
    const s = this.rig.size, R = Math.max(radius, s * 2);
    const extent = R * 3;
    if (this.grid) {
      this.scene.remove(this.grid);
      this.grid.dispose();
    }
    const cells = Math.min(400, Math.max(10, Math.round(extent / (s / 2))));
    this.grid = new THREE.GridHelper(extent, cells, 0x59606e, 0x3a3f4a);
    this.grid.position.y = this.rig.groundHeight;
    this.scene.add(this.grid);
    this.ground.scale.set(extent, extent, 1);
    this.ground.position.y = this.rig.groundHeight + s * 1e-4;
    this.camera.near = s * 0.02;
    this.camera.far = R * 20;
    if (view === 'perspective') {
      this.camera.position.set(R * 0.15, R * 0.95 + s, R * 1.3);
      this.controls.target.set(0, this.rig.groundHeight, 0);
      this.camera.updateProjectionMatrix();
      this.controls.update();
    } else {
      frameSphere(this.camera, this.controls, new THREE.Vector3(0, this.rig.groundHeight, 0), R, view);
    }
    fitShadow(this.light, R * 1.2, s * 0.1, R * 6);
    this.light.position.set(R * 0.8, R * 2.5, R * 1.2);
    this.light.shadow.mapSize.set(2048, 2048);
  }

  /** Aim the camera from preset `view` at every shown agent as last drawn (the whole crowd disc before any is drawn). */
  frameAll(view: ViewName): void {
    const sphere = boundingSphere(this.points, this.rig.points, this.agents.map((a) => !!a));
    if (!sphere) {
      frameSphere(this.camera, this.controls, new THREE.Vector3(0, this.rig.groundHeight, 0), this.rig.size * 2, view);
      return;
    }
    this.group.updateMatrixWorld();
    const centre = new THREE.Vector3(...sphere.centre).applyMatrix4(this.group.matrixWorld);
    frameSphere(this.camera, this.controls, centre, Math.max(sphere.radius, this.rig.size * 0.5), view);
  }

  /** Bones as solid instanced cylinders ('mesh') or as one set of line segments ('lines'). */
  set boneStyle(style: 'mesh' | 'lines') {
    this.style = style;
    this.showSticks();
  }

  /** Draw agents as copies of a character (null: none); they show while showBodies is on. The renderer owns (disposes) them. */
  setBodies(bodies: CrowdBodies | null): void {
    if (this.bodies) {
      this.group.remove(this.bodies.group);
      this.bodies.dispose();
    }
    this.bodies = bodies;
    if (bodies) {
      this.group.add(bodies.group);
      bodies.shadows = this.light.castShadow;
      this.agents.forEach((a, i) => { if (a) { bodies.setAgent(i, a); this.paint(i); } });
    }
    this.showBodies = this.bodiesOn;
  }

  /** Bodies (when there is a character) or sticks. */
  set showBodies(on: boolean) {
    this.bodiesOn = on && !!this.bodies;
    if (this.bodies) this.bodies.group.visible = this.bodiesOn;
    this.showSticks();
  }

  get showBodies(): boolean {
    return this.bodiesOn;
  }

  /** The character the bodies are copies of (its binding, never posed itself), or null. */
  get character(): CrowdBodies['binding'] | null {
    return this.bodies?.binding ?? null;
  }

  /** How many agents are drawn as bodies (0 while sticks are drawn). */
  bodiesShown(): number {
    return this.bodiesOn && this.bodies ? this.bodies.shown() : 0;
  }

  private showSticks(): void {
    this.bones.visible = !this.bodiesOn && this.style === 'mesh';
    this.lines.visible = !this.bodiesOn && this.style === 'lines';
    this.joints.visible = !this.bodiesOn;
  }

  get boneStyle(): 'mesh' | 'lines' {
    return this.style;
  }

  set shadows(on: boolean) {
    this.renderer.shadowMap.enabled = on;
    this.light.castShadow = on;
    this.bones.castShadow = on;
    if (this.bodies) this.bodies.shadows = on;
    (this.bones.material as THREE.Material).needsUpdate = true;
  }

  /** Show (or hide, with null) agent i. */
  setAgent(i: number, agent: PosedAgent | null): void {
    this.agents[i] = agent;
    if (!agent) this.hide(i);
    this.bodies?.setAgent(i, agent);
    this.paint(i);
    // Draw instances only up to the last shown agent (the vertex work of hidden ones is not free).
    let last = -1;
    for (let k = this.capacity - 1; k >= 0; k--) if (this.agents[k]) { last = k; break; }
    this.joints.geometry.setDrawRange(0, (last + 1) * this.rig.points);
    this.bones.count = (last + 1) * this.rig.segments.length;
    this.lines.geometry.setDrawRange(0, (last + 1) * this.rig.segments.length * 2);
  }

  /** Hide every agent. */
  clear(): void {
    this.agents.fill(null);
    this.bodies?.clear();
    this.points.fill(FAR);
    (this.bones.instanceMatrix.array as Float32Array).fill(0);
    this.bones.count = 0;
    this.linePos.fill(FAR);
    this.joints.geometry.setDrawRange(0, 0);
    this.lines.geometry.setDrawRange(0, 0);
    this.bones.instanceMatrix.needsUpdate = true;
    this.joints.geometry.attributes.position.needsUpdate = true;
    this.lines.geometry.attributes.position.needsUpdate = true;
  }

  select(i: number | null): void {
    const old = this.selected;
    this.selected = i;
    if (old !== null) this.paint(old);
    if (i !== null) this.paint(i);
  }

  private hide(i: number): void {
    const P = this.rig.points, S = this.rig.segments.length;
    this.points.fill(FAR, i * P * 3, (i + 1) * P * 3);
    (this.bones.instanceMatrix.array as Float32Array).fill(0, i * S * 16, (i + 1) * S * 16);
    this.linePos.fill(FAR, i * S * 6, (i + 1) * S * 6);
    this.bones.instanceMatrix.needsUpdate = true;
    this.joints.geometry.attributes.position.needsUpdate = true;
    this.lines.geometry.attributes.position.needsUpdate = true;
  }

  private paint(i: number): void {
    const P = this.rig.points, S = this.rig.segments.length;
    const c = i === this.selected ? SELECTED : agentColor(i), dark = c.clone().multiplyScalar(0.7);
    const colors = this.joints.geometry.attributes.color as THREE.BufferAttribute;
    for (let k = 0; k < P; k++) colors.setXYZ(i * P + k, dark.r, dark.g, dark.b);
    const lineColors = this.lines.geometry.attributes.color as THREE.BufferAttribute;
    for (let k = 0; k < S; k++) {
      this.bones.setColorAt(i * S + k, c);
      lineColors.setXYZ(2 * (i * S + k), c.r, c.g, c.b);
      lineColors.setXYZ(2 * (i * S + k) + 1, c.r, c.g, c.b);
    }
    colors.needsUpdate = lineColors.needsUpdate = this.bones.instanceColor!.needsUpdate = true;
    this.bodies?.paint(i, i === this.selected ? agentColor(i) : c, i === this.selected);
  }

  /** Pose every shown agent at playback time t and draw. */
  render(t: number): FrameTiming {
    const t0 = performance.now();
    const P = this.rig.points, segs = this.rig.segments, S = segs.length;
    const bm = this.bones.instanceMatrix.array as Float32Array, lp = this.linePos, mesh = this.style === 'mesh';
    const pts = this.points, bodies = this.bodiesOn ? this.bodies : null;
    bodies?.beginFrame();
    for (let i = 0; i < this.capacity; i++) {
      const agent = this.agents[i];
      if (!agent) continue;
      const base = i * P * 3;
      this.poser.pose(agent, t, pts, base);
      if (bodies) {
        bodies.pose(i, agent, this.poser);
      } else if (mesh) {
        for (let n = 0; n < S; n++) writeBone(bm, (i * S + n) * 16, pts, base + segs[n][0] * 3, base + segs[n][1] * 3);
      } else {
        for (let n = 0; n < S; n++) {
          const o = (i * S + n) * 6, a = base + segs[n][0] * 3, b = base + segs[n][1] * 3;
          lp[o] = pts[a]; lp[o + 1] = pts[a + 1]; lp[o + 2] = pts[a + 2];
          lp[o + 3] = pts[b]; lp[o + 4] = pts[b + 1]; lp[o + 5] = pts[b + 2];
        }
      }
    }
    // Upload only what is in use, not the whole capacity; nothing of the sticks while bodies are
    // drawn (three uploads each body's bone matrices itself, in render()).
    if (!bodies) {
      if (mesh) upload(this.bones.instanceMatrix, this.bones.count * 16);
      else upload(this.lines.geometry.attributes.position as THREE.BufferAttribute, this.lines.geometry.drawRange.count * 3);
      upload(this.joints.geometry.attributes.position as THREE.BufferAttribute, this.joints.geometry.drawRange.count * 3);
    }
    const t1 = performance.now();
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    return { poseMs: t1 - t0, drawMs: performance.now() - t1 };
  }

  /** The agent under client pixel (x, y), or null: the nearest root sphere the mouse ray hits. */
  pick(clientX: number, clientY: number): number | null {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    const rc = new THREE.Raycaster();
    rc.setFromCamera(ndc, this.camera);
    this.group.updateMatrixWorld();
    this.inv.copy(this.group.matrixWorld).invert();
    this.ray.copy(rc.ray).applyMatrix4(this.inv);
    const radius = this.rig.size * 0.5, P = this.rig.points;
    let best: number | null = null, bestT = Infinity;
    for (let i = 0; i < this.capacity; i++) {
      if (!this.agents[i]) continue;
      const p = i * P * 3;
      this.v.set(this.points[p], this.points[p + 1], this.points[p + 2]);
      const d2 = this.ray.distanceSqToPoint(this.v);
      if (d2 > radius * radius) continue;
      const along = this.v.sub(this.ray.origin).dot(this.ray.direction);
      if (along > 0 && along < bestT) { bestT = along; best = i; }
    }
    return best;
  }

  /** Client pixel of agent i's root as last drawn, or null when it is not shown. */
  screenOf(i: number): [number, number] | null {
    if (!this.agents[i]) return null;
    const p = i * this.rig.points * 3;
    this.group.updateMatrixWorld();
    const v = new THREE.Vector3(this.points[p], this.points[p + 1], this.points[p + 2]).applyMatrix4(this.group.matrixWorld).project(this.camera);
    const rect = this.renderer.domElement.getBoundingClientRect();
    return [rect.left + (v.x + 1) / 2 * rect.width, rect.top + (1 - v.y) / 2 * rect.height];
  }

  /** Current root of agent i, file units (null when not shown). */
  rootOf(i: number): [number, number, number] | null {
    if (!this.agents[i]) return null;
    const p = i * this.rig.points * 3;
    return [this.points[p], this.points[p + 1], this.points[p + 2]];
  }
}

/**
 * The sphere (file units) around the points of the agents `shown[i]`: (N, P, 3) `points`, P per
 * agent; the centre of their bounding box and the farthest point's distance from it. Agents
 * not drawn yet (their points still far outside the view) are left out; null when none is left.
 */
export function boundingSphere(points: Float32Array, P: number, shown: boolean[]): { centre: [number, number, number]; radius: number } | null {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  const each = (f: (o: number) => void) => {
    for (let i = 0; i < shown.length; i++) {
      if (!shown[i] || points[i * P * 3] <= FAR / 2) continue;
      for (let n = 0; n < P; n++) f((i * P + n) * 3);
    }
  };
  each((o) => {
    for (let k = 0; k < 3; k++) {
      lo[k] = Math.min(lo[k], points[o + k]);
      hi[k] = Math.max(hi[k], points[o + k]);
    }
  });
  if (!(lo[0] <= hi[0])) return null;
  const c: [number, number, number] = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  let r2 = 0;
  each((o) => { r2 = Math.max(r2, (points[o] - c[0]) ** 2 + (points[o + 1] - c[1]) ** 2 + (points[o + 2] - c[2]) ** 2); });
  return { centre: c, radius: Math.sqrt(r2) };
}

/** Mark the first `count` values of a buffer attribute for upload. */
function upload(attr: THREE.BufferAttribute | THREE.InstancedBufferAttribute, count: number): void {
  attr.clearUpdateRanges();
  attr.addUpdateRange(0, count);
  attr.needsUpdate = true;
}

/** Whether this renderer draws on the CPU (SwiftShader, llvmpipe, ...), from the WebGL renderer string. */
export function softwareRenderer(gl: WebGLRenderingContext | WebGL2RenderingContext): { software: boolean; name: string } {
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
  return { software: /swiftshader|llvmpipe|softpipe|software/i.test(name), name };
}

/** Column-major matrix of a unit-height cylinder (along +Y, centred) stretched from point a to point b of pts. */
export function writeBone(m: Float32Array, o: number, pts: Float32Array, a: number, b: number): void {
  const dx = pts[b] - pts[a], dy = pts[b + 1] - pts[a + 1], dz = pts[b + 2] - pts[a + 2];
  const len = Math.sqrt(dx * dx + dy * dy + dz * dz);
  let yx = 0, yy = 1, yz = 0;
  if (len > 1e-9) { yx = dx / len; yy = dy / len; yz = dz / len; }
  // x = normalize(h x y) with h the world axis least parallel to y; z = x x y.
  let xx: number, xy: number, xz: number;
  if (Math.abs(yy) < 0.9) { xx = yz; xy = 0; xz = -yx; } else { xx = 0; xy = -yz; xz = yy; }
  const xl = Math.sqrt(xx * xx + xy * xy + xz * xz);
  xx /= xl; xy /= xl; xz /= xl;
  const zx = xy * yz - xz * yy, zy = xz * yx - xx * yz, zz = xx * yy - xy * yx;
  const l = Math.max(len, 1e-6);
  m[o] = xx; m[o + 1] = xy; m[o + 2] = xz; m[o + 3] = 0;
  m[o + 4] = yx * l; m[o + 5] = yy * l; m[o + 6] = yz * l; m[o + 7] = 0;
  m[o + 8] = zx; m[o + 9] = zy; m[o + 10] = zz; m[o + 11] = 0;
  m[o + 12] = (pts[a] + pts[b]) / 2; m[o + 13] = (pts[a + 1] + pts[b + 1]) / 2; m[o + 14] = (pts[a + 2] + pts[b + 2]) / 2; m[o + 15] = 1;
}

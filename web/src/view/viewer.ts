/**
 * The three.js stage: every motion (the training clip and each variation) drawn as a skeleton of
 * solid bones and joints, side by side on a ground grid with shadows, under an orbit camera that
 * can follow the motions' roots, frame them all from a preset view, and hide any of them.
 *
 * Layout: motion i starts in slot i along the display X axis; each slot is as wide as that
 * body's own extent on X about its root over all its frames (a chicken facing X takes more room
 * than one facing Z), with a gap of a tenth of the skeleton's size between neighbours.
 *
 * Positions are precomputed per motion (FK of every frame, joints then End Sites, file units) and
 * interpolated between frames at draw time. Bones are matched by the manifest's joint indices,
 * never by name. Z-up skeletons (manifest.features.up_axis == 2) are turned to three.js's Y-up
 * by one rotation of the whole world group; the ground sits at features.ground_height. A page
 * draws more with the motions in `overlay` (file coordinates): a character posed in beforeDraw
 * at frameAt(i, t), with the sticks hidden by setSticks(false).
 */
import * as THREE from 'three';
import type { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { BACKGROUND, fitShadow, frameSphere, orbitInContainer, shadowGround, type ViewName } from './stage';
import type { Rig } from './rig';

export interface Actor {
  label: string;
  color: string;
  /** (F, P, 3) positions of the rig's P points (joints then End Sites), file units. */
  positions: Float64Array;
  frames: number;
}

interface Shown {
  actor: Actor;
  group: THREE.Group;
  joints: THREE.InstancedMesh;
  bones: THREE.InstancedMesh;
  /** Layout shift in file units, so motions stand side by side. */
  shift: THREE.Vector3;
}

/** Display X axis (three.js world) of file axis x: the layout axis for both up axes. */
const LAYOUT_AXIS = 0;

const UP = new THREE.Vector3(0, 1, 0);
/** Colour of highlighted points (the fixed or picked joints). */
const HIGHLIGHT = new THREE.Color('#ffe14d');

/** Whether this browser's WebGL is a CPU rasterizer (headless Chromium, VMs without a GPU). */
function isSoftwareGL(): boolean {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return true;
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return /swiftshader|llvmpipe|software|basic render/i.test(name);
}

export class Viewer {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(45, 1, 0.1, 1000);
  readonly controls: OrbitControls;
  follow = true;
  /** The camera preset "Frame all" looks from. */
  view: ViewName = 'perspective';
  /** True when WebGL runs on a software rasterizer. */
  readonly software: boolean;
  private world = new THREE.Group();
  private light = new THREE.DirectionalLight(0xffffff, 2.2);
  private ground: THREE.Mesh;
  private grid: THREE.GridHelper | null = null;
  private shown: Shown[] = [];
  private rig: Rig | null = null;
  /** Points drawn highlighted (larger, in HIGHLIGHT) on every motion. */
  private highlight = new Set<number>();
  /** Drawn with the motions in file coordinates (the Z-up turn applied): paths on the ground. */
  readonly overlay = new THREE.Group();
  private size = 1;
  /** Whether the stick figures are drawn (false: only what else is posed with them, a character). */
  private sticks = true;
  /** Called by render(t) after the sticks are posed and before drawing (the page poses its characters). */
  beforeDraw: ((t: number) => void) | null = null;
  private lastFollow = new THREE.Vector3();
  /** Time of the last render, seconds. */
  private lastT = 0;
  private tmp = { a: new THREE.Vector3(), b: new THREE.Vector3(), m: new THREE.Matrix4(), q: new THREE.Quaternion(), s: new THREE.Vector3() };

  constructor(container: HTMLElement) {
    this.software = isSoftwareGL();
    // A software rasterizer (SwiftShader, llvmpipe) shares the CPU with the sampler: no MSAA,
    // 1x pixels, a smaller shadow map, and Playback caps the frame rate.
    this.renderer = new THREE.WebGLRenderer({ antialias: !this.software });
    this.renderer.setPixelRatio(this.software ? 1 : Math.min(window.devicePixelRatio, 2));
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = THREE.PCFShadowMap;
    container.appendChild(this.renderer.domElement);
    this.scene.background = new THREE.Color(BACKGROUND);
    this.scene.fog = new THREE.Fog(BACKGROUND, 10, 100);
    this.scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x30343c, 1.2));
    this.light.castShadow = true;
    const shadow = this.software ? 1024 : 2048;
    this.light.shadow.mapSize.set(shadow, shadow);
    this.scene.add(this.light, this.light.target);
    this.ground = shadowGround();
    this.scene.add(this.ground, this.world);
    this.world.add(this.overlay);
    this.controls = orbitInContainer(this.renderer, this.camera, container);
  }

  /** A new skeleton: scale the grid, lights and camera to its size; drop every shown motion. */
  setRig(rig: Rig): void {
    this.clear();
    this.rig = rig;
    this.size = rig.size;
    this.world.rotation.set(rig.upAxis === 2 ? -Math.PI / 2 : 0, 0, 0);
    const s = this.size;
    if (this.grid) this.scene.remove(this.grid);
    const extent = s * 60;
    this.grid = new THREE.GridHelper(extent, 120, 0x59606e, 0x3a3f4a);
    this.grid.position.y = rig.groundHeight;
    this.scene.add(this.grid);
    this.ground.scale.set(extent, extent, 1);
    this.ground.position.y = rig.groundHeight + s * 1e-4;
    const fog = this.scene.fog as THREE.Fog;
    fog.near = s * 10;
    fog.far = s * 28;
    this.camera.near = s * 0.01;
    this.camera.far = s * 400;
    this.camera.updateProjectionMatrix();
    fitShadow(this.light, s * 4, s * 0.1, s * 20);
  }

  clear(): void {
    for (const sh of this.shown) {
      this.world.remove(sh.group);
      sh.joints.geometry.dispose();
      sh.bones.geometry.dispose();
      (sh.joints.material as THREE.Material).dispose();
      (sh.bones.material as THREE.Material).dispose();
    }
    this.shown = [];
  }

  /** The canvas drawn into. */
  get canvas(): HTMLCanvasElement {
    return this.renderer.domElement;
  }

  /** Show these motions side by side (see the file comment), in order; `frame`: then frame them
   *  all (false keeps the camera where the user put it). */
  setActors(actors: Actor[], frame = true): void {
    if (!this.rig) throw new Error('setRig first');
    this.clear();
    const rig = this.rig;
    const gap = this.size * 0.1;
    const r = this.size * 0.012;
    // Each body's extent on the layout axis about its own root, over all frames (legs swinging
    // out count, the root's travel does not).
    const P = rig.points;
    const extents = actors.map((a) => {
      let lo = Infinity, hi = -Infinity;
      const p = a.positions;
      for (let f = 0; f < a.frames; f++) {
        const root = p[f * P * 3 + LAYOUT_AXIS];
        for (let k = 0; k < P; k++) {
          const x = p[(f * P + k) * 3 + LAYOUT_AXIS] - root;
          if (x < lo) lo = x;
          if (x > hi) hi = x;
        }
      }
      return Number.isFinite(lo) ? [lo, hi] : [0, 0];
    });
    const total = extents.reduce((s, [lo, hi]) => s + hi - lo, 0) + gap * Math.max(0, actors.length - 1);
    let left = -total / 2;
    actors.forEach((actor, i) => {
      const color = new THREE.Color(actor.color);
      const mat = new THREE.MeshStandardMaterial({ color, roughness: 0.55, metalness: 0.05 });
      const jointMat = new THREE.MeshStandardMaterial({ color: 0xffffff, roughness: 0.5 }); // per-point colours: setHighlight
      const joints = new THREE.InstancedMesh(new THREE.SphereGeometry(r * 1.6, 12, 8), jointMat, rig.points);
      const bones = new THREE.InstancedMesh(new THREE.CylinderGeometry(r, r, 1, 10, 1), mat, Math.max(1, rig.segments.length));
      for (const m of [joints, bones]) {
        m.castShadow = true;
        m.frustumCulled = false;
      }
      bones.count = rig.segments.length;
      joints.visible = bones.visible = this.sticks;
      const group = new THREE.Group();
      group.add(joints, bones);
      this.world.add(group);
      // Slot i: the body's extent [lo, hi] about its frame-0 root starts at `left`; the other ground axis at 0.
      const p = actor.positions, [lo, hi] = extents[i];
      const shift = new THREE.Vector3(left - lo - p[LAYOUT_AXIS], 0, 0);
      left += hi - lo + gap;
      if (rig.upAxis === 2) shift.y = -p[1];
      else shift.z = -p[2];
      this.shown.push({ actor, group, joints, bones, shift });
    });
    this.paintHighlight();
    this.lastFollow.copy(this.followPoint(0, new THREE.Vector3()));
    if (frame) this.frameAll(0);
  }

  /** Draw these points (joints then End Sites) highlighted on every motion; empty: none. */
  setHighlight(points: Iterable<number>): void {
    this.highlight = new Set(points);
    this.paintHighlight();
  }

  private paintHighlight(): void {
    const c = new THREE.Color();
    for (const sh of this.shown) {
      const own = new THREE.Color(sh.actor.color).multiplyScalar(0.7);
      for (let k = 0; k < (this.rig?.points ?? 0); k++) sh.joints.setColorAt(k, this.highlight.has(k) ? HIGHLIGHT : c.copy(own));
      if (sh.joints.instanceColor) sh.joints.instanceColor.needsUpdate = true;
    }
  }

  /** The layout shift of shown motion i, file units (a path drawn for it is moved the same). */
  shiftOf(i: number): THREE.Vector3 {
    const sh = this.shown[i];
    if (!sh) throw new Error(`no shown motion ${i}`);
    return sh.shift.clone();
  }

  /** Number of shown motions, and whether motion i is visible. */
  get count(): number {
    return this.shown.length;
  }

  isVisible(i: number): boolean {
    return this.shown[i]?.group.visible ?? false;
  }

  /** Every point of shown motion i as posed at time t seconds, in normalized device coordinates, (P * 3). */
  screenPointsAt(i: number, t: number): number[] {
    const sh = this.shown[i];
    if (!sh) throw new Error(`no shown motion ${i}`);
    return this.screenPoints(i, this.frameOf(sh.actor, t));
  }

  /** Where the ray through (ndcX, ndcY) meets the ground, in file coordinates (null: it misses it). */
  groundAt(ndcX: number, ndcY: number): THREE.Vector3 | null {
    if (!this.rig) return null;
    const ray = new THREE.Raycaster();
    this.camera.updateMatrixWorld();
    ray.setFromCamera(new THREE.Vector2(ndcX, ndcY), this.camera);
    const hit = ray.ray.intersectPlane(new THREE.Plane(UP, -this.rig.groundHeight), new THREE.Vector3());
    if (!hit) return null;
    this.world.updateMatrixWorld();
    return this.world.worldToLocal(hit);
  }

  /** Draw the stick figures or not (every shown motion, now and after setActors). */
  setSticks(visible: boolean): void {
    this.sticks = visible;
    for (const sh of this.shown) sh.joints.visible = sh.bones.visible = visible;
  }

  /** Fractional frame shown motion i is drawn at, at time t seconds. */
  frameAt(i: number, t: number): number {
    const sh = this.shown[i];
    if (!sh) throw new Error(`no shown motion ${i}`);
    return this.frameOf(sh.actor, t);
  }

  /** Hide or show shown motion i (its place in the row stays). */
  setVisible(i: number, visible: boolean): void {
    const sh = this.shown[i];
    if (!sh) throw new Error(`no shown motion ${i}`);
    sh.group.visible = visible;
    // Follow the visible motions from here on without a jump of the camera.
    this.lastFollow.copy(this.followPoint(this.lastT, new THREE.Vector3()));
  }

  /** Point the camera, from the current preset view, at every visible motion as posed at time t. */
  frameAll(t: number): void {
    const vis = this.shown.filter((sh) => sh.group.visible);
    const box = new THREE.Box3();
    if (this.rig) {
      this.world.updateMatrixWorld();
      for (const sh of vis.length ? vis : this.shown) {
        const f = this.frameOf(sh.actor, t);
        for (let k = 0; k < this.rig.points; k++) box.expandByPoint(this.pointAt(sh, f, k, this.tmp.a).applyMatrix4(this.world.matrixWorld));
      }
    }
    const sphere = box.isEmpty() ? new THREE.Sphere(new THREE.Vector3(), this.size) : box.getBoundingSphere(new THREE.Sphere());
    frameSphere(this.camera, this.controls, sphere.center, Math.max(sphere.radius, this.size * 0.3), this.view);
    this.lastFollow.copy(this.followPoint(t, new THREE.Vector3()));
  }

  /** Camera position and orbit target, three.js world: [px, py, pz, tx, ty, tz]. */
  cameraState(): number[] {
    const p = this.camera.position, t = this.controls.target;
    return [p.x, p.y, p.z, t.x, t.y, t.z];
  }

  /** Every point of shown motion i at frame f in normalized device coordinates (x, y in -1..1 on
   *  screen, z < 1 in front of the far plane), as the camera sees it now. (P * 3) numbers. */
  screenPoints(i: number, f: number): number[] {
    const pts = this.displayPoints(i, f), out: number[] = [];
    this.camera.updateMatrixWorld();
    for (let k = 0; k < pts.length; k += 3) {
      const v = this.tmp.b.set(pts[k], pts[k + 1], pts[k + 2]).project(this.camera);
      out.push(v.x, v.y, v.z);
    }
    return out;
  }

  /** Every point (joints then End Sites) of shown motion i at frame f, in three.js world
   * coordinates as drawn: Y up whatever the file's up axis, layout shift applied. (P * 3) numbers. */
  displayPoints(i: number, f: number): number[] {
    const sh = this.shown[i];
    if (!sh || !this.rig) throw new Error(`no shown motion ${i}`);
    this.world.updateMatrixWorld();
    const out: number[] = [];
    for (let k = 0; k < this.rig.points; k++) {
      const p = this.pointAt(sh, f, k, this.tmp.a).applyMatrix4(this.world.matrixWorld);
      out.push(p.x, p.y, p.z);
    }
    return out;
  }

  /** Mean root position of the shown motions at time t (display coordinates). */
  private followPoint(t: number, out: THREE.Vector3): THREE.Vector3 {
    out.set(0, 0, 0);
    const vis = this.shown.filter((sh) => sh.group.visible);
    if (!vis.length || !this.rig) return out;
    for (const sh of vis) {
      this.pointAt(sh, this.frameOf(sh.actor, t), 0, this.tmp.a);
      out.add(this.tmp.a);
    }
    out.divideScalar(vis.length);
    this.world.updateMatrixWorld();
    out.applyMatrix4(this.world.matrixWorld);
    out.y = this.rig.groundHeight + this.size * 0.3;
    return out;
  }

  /** Fractional frame of `actor` at time t seconds (looping over its own length). */
  private frameOf(actor: Actor, t: number): number {
    const ft = this.rig!.frameTime;
    const f = t / ft;
    return actor.frames > 1 ? f % (actor.frames - 1) : 0;
  }

  /** Point k of a shown motion at fractional frame f, world-group coordinates (shift applied). */
  private pointAt(sh: Shown, f: number, k: number, out: THREE.Vector3): THREE.Vector3 {
    const P = this.rig!.points;
    const f0 = Math.floor(f), f1 = Math.min(f0 + 1, sh.actor.frames - 1), w = f - f0;
    const p = sh.actor.positions, i0 = (f0 * P + k) * 3, i1 = (f1 * P + k) * 3;
    out.set(p[i0] + w * (p[i1] - p[i0]), p[i0 + 1] + w * (p[i1 + 1] - p[i0 + 1]), p[i0 + 2] + w * (p[i1 + 2] - p[i0 + 2]));
    return out.add(sh.shift);
  }

  /** Pose every shown motion at time t seconds, move the follow camera, and draw. */
  render(t: number): void {
    this.lastT = t;
    const rig = this.rig;
    if (rig) {
      const { a, b, m, q, s } = this.tmp;
      for (const sh of this.shown) {
        const f = this.frameOf(sh.actor, t);
        for (let k = 0; k < rig.points; k++) {
          this.pointAt(sh, f, k, a);
          const grow = this.highlight.has(k) ? 1.6 : 1;
          m.makeScale(grow, grow, grow).setPosition(a.x, a.y, a.z);
          sh.joints.setMatrixAt(k, m);
        }
        rig.segments.forEach(([i, j], n) => {
          this.pointAt(sh, f, i, a);
          this.pointAt(sh, f, j, b);
          b.sub(a);
          const len = b.length();
          q.setFromUnitVectors(UP, len > 1e-12 ? b.clone().divideScalar(len) : UP);
          a.addScaledVector(b, 0.5);
          s.set(1, Math.max(len, 1e-6), 1);
          m.compose(a, q, s);
          sh.bones.setMatrixAt(n, m);
        });
        sh.joints.instanceMatrix.needsUpdate = true;
        sh.bones.instanceMatrix.needsUpdate = true;
      }
      const target = this.followPoint(t, this.tmp.a.clone());
      if (this.follow && this.shown.length) {
        const delta = target.clone().sub(this.lastFollow);
        this.camera.position.add(delta);
        this.controls.target.add(delta);
      }
      this.lastFollow.copy(target);
      const lt = this.follow ? target : this.controls.target;
      this.light.target.position.copy(lt);
      this.light.position.copy(lt).add(new THREE.Vector3(this.size * 2, this.size * 6, this.size * 3));
      this.ground.position.x = lt.x;
      this.ground.position.z = lt.z;
      if (this.grid) {
        const cell = this.size / 2; // 120 divisions over 60 sizes
        this.grid.position.x = Math.round(lt.x / cell) * cell;
        this.grid.position.z = Math.round(lt.z / cell) * cell;
      }
    }
    this.beforeDraw?.(t);
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
  }
}

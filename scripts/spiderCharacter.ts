/**
 * The bundled spider's character (web/public/models/spider/character.glb): a simple skinned
 * spider body on the spider clip's skeleton, made by the project itself. Written by
 * `node scripts/make-spider-character.mjs`; tests/web/character-asset.test.ts rebuilds it in
 * memory from this module and fails when the committed file is stale.
 *
 * What the body is, in the clip's own units (file units) and rest pose (every OFFSET, identity
 * rotations; the skeleton's size s is its rest-pose bounding-box diagonal, export/gltfBody.ts):
 * - the cephalothorax, an ellipsoid around the Thorax joint that holds the roots of the legs and
 *   palps, rigid with Thorax;
 * - the abdomen, an ellipsoid along the Abdomen joint -> its End Site, rigid with Abdomen;
 * - the waist, a short tube from inside the cephalothorax to inside the abdomen, blended
 *   linearly from Thorax to Abdomen along its length;
 * - each leg and palp (every chain of single children from a child of Thorax to an End Site), a
 *   tapered tube of LEG_SIDES sides along the joints, closed by a point at the tip. Each part of
 *   the tube between two joints follows the joint it hangs from; around every joint the weights
 *   blend linearly from the parent's part to the child's over +-h (h: a quarter of the shorter
 *   neighbouring part, at most 2.5 tube radii), 50/50 at the joint itself, with rings at -h, 0
 *   and +h; the first joint blends with Thorax the same way. At most two joints per vertex, the
 *   weights sum to 1.
 * It is low-poly on purpose (742 vertices): a crowd draws one copy per agent, and a browser
 * without a GPU skins every vertex on the CPU (twice the vertices measured twice the frame time
 * of 200 bodies on SwiftShader).
 * The GLB is export/gltf.ts's glbScene with this body instead of the stick figure: one scene
 * "spider" holding the armature (a node per BVH joint, named as in the BVH, at its OFFSET; End
 * Sites as "<joint>_End" leaves) and the skinned mesh "spider_body", one material, no animation.
 */
import * as THREE from 'three';
import { GLTFExporter } from 'three/examples/jsm/exporters/GLTFExporter.js';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';
import { parseBvh, type LocalPose, type Skeleton } from '../web/src/core/index';
import { glbScene } from '../web/src/export/gltf';
import { restPoints } from '../web/src/export/gltfBody';

export const CHARACTER_NAME = 'spider';
/** The body's colour (sRGB), a dark amber brown. */
export const CHARACTER_COLOR = '#8a5a32';
/** Sides of every leg and palp tube, and of the waist. */
const LEG_SIDES = 5;

type V3 = [number, number, number];
/** One vertex's skin: two joints and the first one's weight (the second gets 1 - w). */
type Skin = [number, number, number];

/** Collects one part's vertices (positions, skin), triangles, and lets three compute its normals. */
class Part {
  pos: number[] = [];
  idx: number[] = [];
  skin: Skin[] = [];
  add(p: THREE.Vector3, s: Skin): number {
    this.pos.push(p.x, p.y, p.z);
    this.skin.push(s);
    return this.skin.length - 1;
  }
  geometry(): THREE.BufferGeometry {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(this.pos, 3));
    g.setIndex(this.idx);
    g.computeVertexNormals();
    return withSkin(g, (v) => this.skin[v]);
  }
}

/** skinIndex / skinWeight of `geo` from skin(v): at most two joints; an unused slot has joint 0 and weight 0. */
function withSkin(geo: THREE.BufferGeometry, skin: (v: number) => Skin): THREE.BufferGeometry {
  const n = geo.getAttribute('position').count;
  const idx = new Uint16Array(n * 4), w = new Float32Array(n * 4);
  for (let v = 0; v < n; v++) {
    const [a, b, wa] = skin(v);
    idx[v * 4] = wa > 0 ? a : b;
    w[v * 4] = 1;
    if (wa > 0 && wa < 1 && a !== b) {
      idx[v * 4 + 1] = b;
      w[v * 4] = wa;
      w[v * 4 + 1] = 1 - wa;
    }
  }
  geo.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(idx, 4));
  geo.setAttribute('skinWeight', new THREE.Float32BufferAttribute(w, 4));
  return geo;
}

/** An ellipsoid with semi-axes (rx, ry, rz) along (X, Y, Z) turned so that Z points along `axis`, centred at c, rigid with joint j. */
function ellipsoid(c: THREE.Vector3, r: V3, axis: THREE.Vector3, j: number): THREE.BufferGeometry {
  const g = new THREE.SphereGeometry(1, 10, 7);
  g.deleteAttribute('uv');
  const turn = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 0, 1), axis.clone().normalize());
  g.applyMatrix4(new THREE.Matrix4().compose(c, turn, new THREE.Vector3(...r))); // normals by the normal matrix
  return withSkin(g, () => [j, j, 1]);
}

/**
 * A tube along the points `pts` (K, at least 2) with radius radius(u) at arc-length fraction u,
 * rings at `rings` (arc lengths, increasing, from 0 to below the last point) and a tip vertex at
 * the last point; skin(x) gives the skin of a ring at arc length x. Open at its start.
 */
function tube(part: Part, pts: THREE.Vector3[], rings: number[], radius: (u: number) => number, skin: (x: number) => Skin, tipSkin: Skin): void {
  const seg: number[] = [0];
  for (let k = 1; k < pts.length; k++) seg.push(seg[k - 1] + pts[k].distanceTo(pts[k - 1]));
  const total = seg[seg.length - 1];
  const dirs = pts.slice(1).map((p, k) => p.clone().sub(pts[k]).normalize());
  // A side vector perpendicular to the first direction, carried along by the smallest turn (no twist).
  let side = new THREE.Vector3(0, 1, 0);
  if (Math.abs(side.dot(dirs[0])) > 0.9) side.set(1, 0, 0);
  side.sub(dirs[0].clone().multiplyScalar(side.dot(dirs[0]))).normalize();
  let prevDir = dirs[0].clone();
  const starts: number[] = [];
  for (const x of rings) {
    let k = 0;
    while (k < dirs.length - 1 && seg[k + 1] <= x) k++;
    const d = dirs[k];
    side.applyQuaternion(new THREE.Quaternion().setFromUnitVectors(prevDir, d)).normalize();
    prevDir = d.clone();
    const up = new THREE.Vector3().crossVectors(d, side);
    const centre = pts[k].clone().addScaledVector(d, x - seg[k]), r = radius(x / total), s = skin(x);
    starts.push(part.skin.length);
    for (let i = 0; i < LEG_SIDES; i++) {
      const a = (2 * Math.PI * i) / LEG_SIDES;
      part.add(centre.clone().addScaledVector(side, r * Math.cos(a)).addScaledVector(up, r * Math.sin(a)), s);
    }
  }
  const tip = part.add(pts[pts.length - 1], tipSkin);
  for (let q = 0; q < starts.length; q++) {
    for (let i = 0; i < LEG_SIDES; i++) {
      const a = starts[q] + i, b = starts[q] + ((i + 1) % LEG_SIDES);
      if (q + 1 < starts.length) {
        const c = starts[q + 1] + i, d = starts[q + 1] + ((i + 1) % LEG_SIDES);
        part.idx.push(a, b, d, a, d, c);
      } else {
        part.idx.push(a, b, tip);
      }
    }
  }
}

/** The chains of single children from each child of `from` down to an End Site: joint indices, and the End Site's index. */
function chains(sk: Skeleton, from: number): { joints: number[]; end: number }[] {
  const kids = (j: number) => sk.parents.flatMap((p, c) => (p === j ? [c] : []));
  const out: { joints: number[]; end: number }[] = [];
  for (const first of kids(from)) {
    const joints = [first];
    for (let k = kids(first); k.length === 1; k = kids(k[0])) joints.push(k[0]);
    const last = joints[joints.length - 1];
    const end = sk.end_sites.findIndex((e) => e.parent === last);
    if (kids(last).length === 0 && end >= 0) out.push({ joints, end });
  }
  return out;
}

/** The spider body's geometry (see the file comment): positions and normals in file units, skin indices over the J joints then the E End Sites. */
export function spiderBody(sk: Skeleton): THREE.BufferGeometry {
  const J = sk.names.length;
  const thorax = sk.names.indexOf('Thorax'), abdomen = sk.names.indexOf('Abdomen');
  if (thorax < 0 || abdomen < 0) throw new Error(`the spider body needs joints named Thorax and Abdomen; this skeleton has ${sk.names.join(', ')}`);
  const abdEnd = sk.end_sites.findIndex((e) => e.parent === abdomen);
  if (abdEnd < 0) throw new Error('the spider body needs an End Site under Abdomen (the abdomen\'s tip)');
  const { points, size } = restPoints(sk);
  const at = (n: number) => new THREE.Vector3(points[n * 3], points[n * 3 + 1], points[n * 3 + 2]);
  const T = at(thorax), A = at(abdomen), tip = at(J + abdEnd);
  const legs = chains(sk, thorax);
  if (!legs.length) throw new Error('the spider body needs legs: chains of joints from Thorax to an End Site');
  // The cephalothorax holds every leg's first joint: its semi-axes reach 1.15 times as far as they do.
  let rx = 0, rz = 0;
  for (const l of legs) {
    const p = at(l.joints[0]).sub(T);
    rx = Math.max(rx, Math.abs(p.x));
    rz = Math.max(rz, Math.abs(p.z));
  }
  rx = Math.max(rx * 1.15, 0.02 * size);
  rz = Math.max(rz * 1.15, 0.02 * size);
  const parts: THREE.BufferGeometry[] = [ellipsoid(T, [rx, 0.45 * Math.min(rx, rz), rz], new THREE.Vector3(0, 0, 1), thorax)];
  const axis = tip.clone().sub(A), len = axis.length();
  const abdR = Math.max(0.55 * len, 1.2 * Math.min(rx, rz));
  parts.push(ellipsoid(A.clone().addScaledVector(axis, 0.5), [0.7 * abdR, 0.55 * abdR, 0.55 * len], axis, abdomen));
  // The waist: from inside the cephalothorax (its back, 0.6 of the way from T to A) to inside the abdomen.
  const waist = new Part(), w0 = T.clone().lerp(A, 0.6), w1 = A.clone().addScaledVector(axis, 0.12);
  const wl = w0.distanceTo(w1);
  tube(waist, [w0, w1], [0, wl / 3, (2 * wl) / 3], () => 0.28 * Math.min(rx, rz), (x) => [thorax, abdomen, 1 - x / wl], [abdomen, abdomen, 1]);
  parts.push(waist.geometry());
  const legR = 0.2 * Math.min(rx, rz);
  for (const l of legs) {
    const pts = [...l.joints.map(at), at(J + l.end)];
    const joints = [thorax, ...l.joints];
    const arc: number[] = [0];
    for (let k = 1; k < pts.length; k++) arc.push(arc[k - 1] + pts[k].distanceTo(pts[k - 1]));
    const total = arc[arc.length - 1];
    const palp = /palp/i.test(sk.names[l.joints[0]]);
    const r0 = palp ? 0.55 * legR : legR, r1 = 0.2 * r0;
    const radius = (u: number) => r0 + (r1 - r0) * u;
    // Blend half-width around joint k (arc[k]); the first joint only has a part after it.
    const half = (k: number) => Math.min(0.25 * (k > 0 ? Math.min(arc[k] - arc[k - 1], arc[k + 1] - arc[k]) : arc[1]), 2.5 * radius(arc[k] / total));
    const rings: number[] = [];
    for (let k = 0; k < pts.length - 1; k++) {
      const h = half(k);
      if (k > 0) rings.push(arc[k] - h);
      rings.push(arc[k], arc[k] + h);
    }
    rings.push(arc[pts.length - 1] - 0.5 * (arc[pts.length - 1] - arc[pts.length - 2]));
    rings.sort((a, b) => a - b);
    // Around joint k: from joints[k] (the parent's part) to joints[k + 1] over [arc[k] - h, arc[k] + h].
    const skin = (x: number): Skin => {
      let k = 0;
      while (k + 1 < pts.length - 1 && x >= (arc[k] + arc[k + 1]) / 2) k++;
      const h = half(k), t = Math.min(1, Math.max(0, 0.5 + (x - arc[k]) / (2 * h)));
      return [joints[k], joints[k + 1], 1 - t];
    };
    const leg = new Part();
    tube(leg, pts, rings, radius, skin, [l.joints[l.joints.length - 1], 0, 1]);
    parts.push(leg.geometry());
  }
  const body = mergeGeometries(parts);
  if (!body) throw new Error('could not merge the spider body\'s parts');
  for (const g of parts) g.dispose();
  return body;
}

/** The spider character's scene: export/gltf.ts's armature of `sk` in its rest pose, with spiderBody(sk) as the skinned mesh. */
export function spiderScene(sk: Skeleton): THREE.Scene {
  const J = sk.names.length;
  const rest: LocalPose = { frames: 1, joints: J, trans: new Float64Array(sk.offsets.flat()), rots: new Float64Array(J * 9) };
  for (let j = 0; j < J; j++) rest.rots[j * 9] = rest.rots[j * 9 + 4] = rest.rots[j * 9 + 8] = 1;
  const { scene } = glbScene({ skeleton: sk, pose: rest, frameTime: 1, upAxis: 1, name: CHARACTER_NAME, color: CHARACTER_COLOR });
  const mesh = scene.children.find((o) => (o as THREE.SkinnedMesh).isSkinnedMesh) as THREE.SkinnedMesh;
  mesh.geometry.dispose();
  mesh.geometry = spiderBody(sk);
  return scene;
}

/**
 * The character GLB (binary glTF 2.0) for the skeleton of the BVH text `bvh` (the bundled
 * clip.bvh), a Y-up clip. GLTFExporter reads its buffers with FileReader: in node, give it one
 * first (scripts/make-spider-character.mjs and tests/web/glb.ts do).
 */
export async function spiderCharacterGlb(bvh: string, source = 'clip.bvh'): Promise<ArrayBuffer> {
  const { skeleton } = parseBvh(bvh, source);
  const out = await new GLTFExporter().parseAsync(spiderScene(skeleton), { binary: true, onlyVisible: false });
  if (!(out instanceof ArrayBuffer)) throw new Error('GLTFExporter returned glTF JSON where a GLB was asked for');
  return out;
}

/**
 * The stick figure of the viewer as one skinned mesh for the GLB export: a closed cylinder per
 * bone (joint -> child joint, joint -> its End Site) and a sphere on every point, with the
 * viewer's proportions (view/viewer.ts: bone radius 0.012 of the skeleton's size, 10 sides;
 * joint spheres 1.6 times as wide, 12 x 8 segments), built in the rest pose (every OFFSET,
 * identity rotations) in file units.
 *
 * Each vertex has a position and a normal (no texture coordinates). Skinning is rigid, one joint per vertex with weight 1: a bone's cylinder follows the joint it
 * hangs from, except that the far ring follows the child when the child has position channels
 * (its offset changes, and the cylinder stretches to it); a sphere follows its joint, an End
 * Site's sphere its joint. Skin joint indices: 0..J-1 the joints, J + e the End Site e (they
 * carry no vertices, so importers give each bone a tail).
 */
import * as THREE from 'three';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';
import { endSitePositions, fk } from '../core/index';
import type { LocalPose, Skeleton } from '../core/index';

/** Bone radius as a fraction of the skeleton's size, and the joint spheres' radius in bone radii (view/viewer.ts). */
export const BONE_RADIUS = 0.012;
export const JOINT_SPHERE = 1.6;

/** Rest-pose points (J + E, 3), joints then End Sites, file units, and their bounding-box diagonal (1 for a single point). */
export function restPoints(sk: Skeleton): { points: Float64Array; size: number } {
  const J = sk.names.length, E = sk.end_sites.length;
  const rest: LocalPose = { frames: 1, joints: J, trans: new Float64Array(sk.offsets.flat()), rots: new Float64Array(J * 9) };
  for (let j = 0; j < J; j++) rest.rots[j * 9] = rest.rots[j * 9 + 4] = rest.rots[j * 9 + 8] = 1;
  const { pos, glob } = fk(sk.parents, rest);
  const points = new Float64Array((J + E) * 3);
  points.set(pos);
  points.set(endSitePositions(sk.end_sites, pos, glob, 1, J), J * 3);
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let n = 0; n < J + E; n++) {
    for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], points[n * 3 + k]); hi[k] = Math.max(hi[k], points[n * 3 + k]); }
  }
  const size = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  return { points, size: size > 1e-9 ? size : 1 };
}

/** `geo` with skinIndex / skinWeight: vertex v bound (weight 1) to joint(v) of the skin. */
function skinned(geo: THREE.BufferGeometry, joint: (v: number) => number): THREE.BufferGeometry {
  const n = geo.getAttribute('position').count;
  const idx = new Uint16Array(n * 4), w = new Float32Array(n * 4);
  for (let v = 0; v < n; v++) {
    idx[v * 4] = joint(v);
    w[v * 4] = 1;
  }
  geo.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(idx, 4));
  geo.setAttribute('skinWeight', new THREE.Float32BufferAttribute(w, 4));
  return geo;
}

/** The bind-pose body of `sk` (see the file comment): positions in file units, indexed triangles, skinned. */
export function boneBody(sk: Skeleton): THREE.BufferGeometry {
  const J = sk.names.length;
  if (J + sk.end_sites.length > 65535) throw new Error(`a GLB skin holds at most 65535 joints and End Sites, this skeleton has ${J + sk.end_sites.length}`);
  const { points, size } = restPoints(sk);
  const r = size * BONE_RADIUS;
  const at = (n: number) => new THREE.Vector3(points[n * 3], points[n * 3 + 1], points[n * 3 + 2]);
  const moving = sk.channels.map((c) => c.some((ch) => ch.endsWith('position')));
  const parts: THREE.BufferGeometry[] = [];
  // Bones: [from joint, to point, skin index of the far ring].
  const bones: [number, number, number][] = [];
  for (let j = 1; j < J; j++) bones.push([sk.parents[j], j, moving[j] ? j : sk.parents[j]]);
  sk.end_sites.forEach((e, k) => bones.push([e.parent, J + k, e.parent]));
  const Y = new THREE.Vector3(0, 1, 0);
  for (const [p, q, far] of bones) {
    const a = at(p), d = at(q).sub(a), len = d.length();
    if (len < 1e-9 * size) continue;
    const geo = new THREE.CylinderGeometry(r, r, len, 10, 1);
    const y = geo.getAttribute('position');
    const top: boolean[] = [];
    for (let v = 0; v < y.count; v++) top.push(y.getY(v) > 0);
    geo.translate(0, len / 2, 0);
    geo.applyQuaternion(new THREE.Quaternion().setFromUnitVectors(Y, d.normalize()));
    geo.translate(a.x, a.y, a.z);
    parts.push(skinned(geo, (v) => (top[v] ? far : p)));
  }
  for (let n = 0; n < points.length / 3; n++) {
    const geo = new THREE.SphereGeometry(r * JOINT_SPHERE, 12, 8);
    const c = at(n);
    geo.translate(c.x, c.y, c.z);
    const joint = n < J ? n : sk.end_sites[n - J].parent;
    parts.push(skinned(geo, () => joint));
  }
  for (const g of parts) g.deleteAttribute('uv'); // no texture: texture coordinates would only add bytes
  const body = mergeGeometries(parts);
  if (!body) throw new Error('could not merge the bone geometry');
  for (const g of parts) g.dispose();
  return body;
}

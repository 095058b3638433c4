/**
 * The crowd's bodies (web/src/view/crowdBodies.ts): each agent's copy of the bundled spider
 * character, posed from the same Poser call that places the agent's points, puts every bone
 * (the joints' and the End Sites') where the poser puts that joint: at every whole frame within
 * 1e-4 of the skeleton's size, placed and turned, in a later cycle of a loop with its travel
 * carried, and for a Z-up skeleton; the root also between frames, and across a loop's seam the
 * nearer frame. Copies are independent.
 */
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as THREE from 'three';
import { describe, expect, it } from 'vitest';
import { localPoseFromBvh, parseBvh, type Cycle, type Skeleton } from '../../web/src/core';
import { restPoints } from '../../web/src/export/gltfBody';
import { CrowdBodies, loadCrowdBodies } from '../../web/src/view/crowdBodies';
import { Poser, type PosedAgent } from '../../web/src/view/poser';
import { ROOT } from './util';

const dir = resolve(ROOT, 'web/public/models/spider');
const clip = parseBvh(readFileSync(resolve(dir, 'clip.bvh'), 'utf8'), 'clip.bvh');
const sk = clip.skeleton, J = sk.names.length, E = sk.end_sites.length;
const pose = localPoseFromBvh(sk, clip.data, 60);
const glb = (() => { const b = readFileSync(resolve(dir, 'character.glb')); return b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength); })();
const character = { bytes: glb, name: 'character.glb' };
const size = restPoints(sk).size;

/** World positions (J + E, 3) of body i's joint bones, then its End Site bones, in the bodies' group frame. */
function bonePositions(bodies: CrowdBodies, i: number, skel: Skeleton): Float64Array {
  const root = bodies.bodyOf(i)!, out = new Float64Array((J + E) * 3), v = new THREE.Vector3();
  const names = [...skel.names, ...skel.end_sites.map((e) => `${skel.names[e.parent]}_End`)];
  names.forEach((n, k) => {
    const b = root.getObjectByName(n);
    if (!b) throw new Error(`body ${i} has no bone ${n}`);
    b.getWorldPosition(v);
    out.set([v.x, v.y, v.z], k * 3);
  });
  return out;
}

function worst(a: ArrayLike<number>, b: ArrayLike<number>, from = 0, to = a.length): number {
  let w = 0;
  for (let k = from; k < to; k++) w = Math.max(w, Math.abs(a[k] - b[k]));
  return w;
}

/** Pose agent i at time t with the poser, then its body; the poser's points (P, 3) and the body's bones. */
function both(bodies: CrowdBodies, poser: Poser, i: number, agent: PosedAgent, t: number, skel = sk) {
  const pts = new Float32Array((J + E) * 3);
  poser.pose(agent, t, pts);
  bodies.beginFrame();
  bodies.pose(i, agent, poser);
  return { pts, bones: bonePositions(bodies, i, skel) };
}

describe('crowd bodies', () => {
  it('put every bone where the poser puts its joint, placed, at every whole frame and in a carried loop\'s later cycles', async () => {
    const bodies = await loadCrowdBodies(character, sk, 1, 4);
    expect(bodies.binding.missing).toEqual([]);
    const poser = new Poser(sk.parents, sk.end_sites, 1, clip.frameTime);
    const cycle: Cycle = { yaw: 0.4, da: 7, db: -3 };
    const agents: PosedAgent[] = [
      { pose, cycle: null, placement: { a: 25, b: -40, heading: 2.1 }, t0: 0 },
      { pose, cycle, placement: { a: -60, b: 15, heading: -0.6 }, t0: 0.5 },
    ];
    agents.forEach((a, i) => bodies.setAgent(i, a));
    let max = 0;
    for (const [i, a] of agents.entries()) {
      for (const f of [0, 1, 17, 42, 59, 60 + 13, 180 + 5]) {
        const { pts, bones } = both(bodies, poser, i, a, a.t0 + f * clip.frameTime + 1e-9);
        max = Math.max(max, worst(pts, bones));
      }
    }
    expect(max).toBeLessThan(1e-4 * size);
    // The check can fail: a frame later is far off.
    const { bones } = both(bodies, poser, 1, agents[1], agents[1].t0 + 30 * clip.frameTime + 1e-9);
    const { pts } = both(bodies, poser, 0, agents[1], agents[1].t0 + 33 * clip.frameTime + 1e-9);
    expect(worst(pts, bones)).toBeGreaterThan(1e-2 * size);
  });

  it('between frames the root is where the poser blends it, the rest close to the blended joints', async () => {
    const bodies = await loadCrowdBodies(character, sk, 1, 1);
    const poser = new Poser(sk.parents, sk.end_sites, 1, clip.frameTime);
    const agent: PosedAgent = { pose, cycle: { yaw: -0.2, da: 4, db: 9 }, placement: { a: 3, b: 4, heading: 1 }, t0: 0 };
    bodies.setAgent(0, agent);
    for (const u of [0.25, 0.5, 0.8, 60 + 30.3]) {
      const { pts, bones } = both(bodies, poser, 0, agent, u * clip.frameTime);
      expect(worst(pts, bones, 0, 3)).toBeLessThan(1e-4 * size);
      expect(worst(pts, bones)).toBeLessThan(0.02 * size);
    }
    // Across the loop's seam (frame 59 into the next cycle's frame 0) the body shows the nearer frame.
    for (const [u, shown] of [[59.3, 59], [59.7, 60]]) {
      const { bones } = both(bodies, poser, 0, agent, u * clip.frameTime);
      const { pts } = both(bodies, poser, 0, agent, shown * clip.frameTime + 1e-9);
      expect(worst(pts, bones)).toBeLessThan(1e-4 * size);
    }
  });

  it('stand on a Z-up skeleton the same way (the spider turned to Z-up, its character too)', async () => {
    // The same skeleton with Z up: offsets (x, y, z) -> (x, -z, y), and a character turned alike.
    const turn = (o: number[]) => [o[0], -o[2], o[1]];
    const skZ: Skeleton = { ...sk, offsets: sk.offsets.map(turn), end_sites: sk.end_sites.map((e) => ({ ...e, offset: turn(e.offset) })) };
    const bodies = await loadCrowdBodies(character, skZ, 2, 1);
    expect(bodies.binding.axes).not.toBe('identity');
    const poser = new Poser(skZ.parents, skZ.end_sites, 2, clip.frameTime);
    const R = new THREE.Matrix3().set(1, 0, 0, 0, 0, -1, 0, 1, 0), m = new THREE.Matrix3(), q = new THREE.Matrix3();
    const rots = pose.rots.slice(), trans = pose.trans.slice();
    for (let k = 0; k < pose.frames * J; k++) {
      m.fromArray(Array.from(pose.rots.subarray(k * 9, k * 9 + 9))).transpose(); // row-major -> three
      q.copy(R).multiply(m).multiply(R.clone().transpose()).transpose();
      rots.set(q.toArray(), k * 9);
      trans.set(turn(Array.from(pose.trans.subarray(k * 3, k * 3 + 3))), k * 3);
    }
    const agent: PosedAgent = { pose: { ...pose, rots, trans }, cycle: null, placement: { a: 10, b: 20, heading: 0.9 }, t0: 0 };
    bodies.setAgent(0, agent);
    let max = 0;
    for (const f of [0, 9, 31]) {
      const { pts, bones } = both(bodies, poser, 0, agent, f * clip.frameTime + 1e-9, skZ);
      max = Math.max(max, worst(pts, bones));
    }
    expect(max).toBeLessThan(1e-4 * size);
  });

  it('are separate copies with their own materials, hidden and shown by slot', async () => {
    const bodies = await loadCrowdBodies(character, sk, 1, 3);
    const a: PosedAgent = { pose, cycle: null, placement: { a: 0, b: 0, heading: 0 }, t0: 0 };
    bodies.setAgent(0, a);
    bodies.setAgent(2, a);
    expect(bodies.bodyOf(1)).toBeNull();
    const b0 = bodies.bodyOf(0)!, b2 = bodies.bodyOf(2)!;
    expect(b0).not.toBe(b2);
    expect(bodies.group.children).toHaveLength(2);
    const mat = (o: THREE.Object3D) => { let m: THREE.Material | null = null; o.traverse((x) => { if ((x as THREE.Mesh).isMesh) m = (x as THREE.Mesh).material as THREE.Material; }); return m!; };
    expect(mat(b0)).not.toBe(mat(b2));
    bodies.paint(0, new THREE.Color(1, 0, 0), false);
    bodies.paint(2, new THREE.Color(0, 0, 1), true);
    expect((mat(b0) as THREE.MeshStandardMaterial).color.equals((mat(b2) as THREE.MeshStandardMaterial).color)).toBe(false);
    expect((mat(b2) as THREE.MeshStandardMaterial).emissive.r).toBeGreaterThan(0);
    bodies.setAgent(2, null);
    expect(b2.visible).toBe(false);
    bodies.setAgent(2, a);
    expect(bodies.bodyOf(2)).toBe(b2);
    expect(b2.visible).toBe(true);
    bodies.clear();
    expect(b0.visible || b2.visible).toBe(false);
  });
});

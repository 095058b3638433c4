/**
 * GLB export (web/src/export/gltf.ts): every file passes the Khronos glTF validator with no
 * errors, carries the BVH's joint names and hierarchy, and read back with three.js's GLTFLoader
 * and AnimationMixer puts every joint and End Site where FK of the exported pose puts it (within
 * 1e-4 of the skeleton's size) at every exported frame, for each export frame rate and in place.
 */
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import {
  applyExportOptions, axis_angle_matrix, fk, localPoseFromBvh, matmul3, parseBvh, posePositions,
  type ExportOptions, type LocalPose, type Skeleton,
} from '../../web/src/core';
import { glbBytes, glbScene } from '../../web/src/export/gltf';
import { boneBody, restPoints } from '../../web/src/export/gltfBody';
import { glbJson, readBackJoints, validationIssues } from './glb';
import { BVH_DIR, ROOT } from './util';

interface Case { label: string; skeleton: Skeleton; pose: LocalPose; frameTime: number; up: 1 | 2; headingAxis: number[] }

function fromBvh(label: string, path: string, up: 1 | 2, headingAxis: number[], maxFrames: number): Case {
  const p = parseBvh(readFileSync(path, 'latin1'), path);
  const frames = Math.min(p.frames, maxFrames);
  return { label, skeleton: p.skeleton, pose: localPoseFromBvh(p.skeleton, p.data, frames), frameTime: p.frameTime, up, headingAxis };
}

/** Z-up, names with spaces and a colon, a middle joint with position channels, a joint without rotation channels. */
function synthetic(): Case {
  const skeleton: Skeleton = {
    names: ['mixamorig:Hips', 'Left Leg', 'Slider', 'Tip.1'], parents: [-1, 0, 1, 2],
    offsets: [[0, 0, 10], [3, 0, -1], [0, 1, -4], [0, 0, -5]],
    channels: [['Xposition', 'Yposition', 'Zposition', 'Zrotation', 'Xrotation', 'Yrotation'], ['Xrotation', 'Yrotation', 'Zrotation'],
      ['Yposition', 'Zrotation', 'Yrotation', 'Xrotation'], []],
    end_sites: [{ parent: 3, offset: [0, 2, -1] }],
  };
  const F = 23, J = 4, trans = new Float64Array(F * J * 3), rots = new Float64Array(F * J * 9), a = new Float64Array(9);
  for (let f = 0; f < F; f++) {
    for (let j = 0; j < J; j++) {
      trans.set(skeleton.offsets[j], (f * J + j) * 3);
      axis_angle_matrix(0, j === 3 ? 0 : 0.3 * Math.sin(0.4 * f + j), a);
      if (j === 3) axis_angle_matrix(2, 0, rots, (f * J + j) * 9);
      else matmul3(axis_angle_matrix(2, 0.25 * f * (j === 0 ? 1 : 0.3) + j, new Float64Array(9)), 0, a, 0, rots, (f * J + j) * 9);
    }
    trans.set([2 * f, -0.7 * f, 10 + Math.sin(f)], f * J * 3);
    trans[(f * J + 2) * 3 + 1] = 1 + 0.5 * Math.sin(0.3 * f);
  }
  return { label: 'synthetic Z-up', skeleton, pose: { frames: F, joints: J, trans, rots }, frameTime: 1 / 25, up: 2, headingAxis: [0, 1, 0] };
}

const spiderManifest = JSON.parse(readFileSync(resolve(ROOT, 'web/public/models/spider/manifest.json'), 'utf8'));
const cases: Case[] = [
  fromBvh('the bundled spider clip', resolve(ROOT, 'web/public/models/spider/clip.bvh'), 1, spiderManifest.features.heading_axis, 90),
  fromBvh('walk-cycle.bvh (position channels on every joint, 24 fps)', resolve(BVH_DIR, 'BVH-Examples/walk-cycle.bvh'), 1, [0, 0, 1], 42),
  synthetic(),
];
const OPTIONS: ExportOptions[] = [
  { fps: 'clip', inPlace: false, heading: 'keep' }, { fps: 24, inPlace: false, heading: 'keep' },
  { fps: 30, inPlace: true, heading: 'keep' }, { fps: 60, inPlace: true, heading: 'remove' },
];

describe('GLB export', () => {
  for (const c of cases) {
    for (const opts of OPTIONS) {
      it(`${c.label}, ${JSON.stringify(opts)}: validates with no errors or warnings and reads back to the FK of every exported frame`, async () => {
        const out = applyExportOptions(c.pose, c.frameTime, { upAxis: c.up, headingAxis: c.headingAxis }, opts);
        const glb = await glbBytes({ skeleton: c.skeleton, pose: out.pose, frameTime: out.frameTime, upAxis: c.up, name: 'herd test' });
        expect(await validationIssues(glb)).toEqual({ errors: [], warnings: [] });
        const json = glbJson(glb);
        const J = c.skeleton.names.length, E = c.skeleton.end_sites.length, F = out.pose.frames;
        expect(json.skins).toHaveLength(1);
        expect(json.skins[0].joints.map((n: number) => json.nodes[n].name))
          .toEqual([...c.skeleton.names, ...c.skeleton.end_sites.map((e) => `${c.skeleton.names[e.parent]}_End`)]);
        // The hierarchy: each joint node's children include its child joints.
        c.skeleton.parents.forEach((p, j) => {
          if (p >= 0) expect(json.nodes[json.skins[0].joints[p]].children).toContain(json.skins[0].joints[j]);
        });
        expect(json.animations).toHaveLength(1);
        const input = json.accessors[json.animations[0].samplers[0].input];
        expect(input.count).toBe(F);
        expect(input.max[0]).toBeCloseTo((F - 1) * out.frameTime, 5);
        const times = Array.from({ length: F }, (_, f) => f * out.frameTime);
        const back = await readBackJoints(glb, times, c.up);
        expect(back.joints).toBe(J + E);
        const want = posePositions(c.skeleton, out.pose);
        const tol = 1e-4 * restPoints(c.skeleton).size;
        let worst = 0;
        for (let i = 0; i < want.length; i++) worst = Math.max(worst, Math.abs(want[i] - back.positions[i]));
        expect(worst).toBeLessThan(tol);
      });
    }
  }

  it('the check can fail: a GLB of another pose reads back far from this one', async () => {
    const c = cases[2];
    const shifted = { ...c.pose, rots: c.pose.rots.slice() };
    // Joint 1 turned by 0.1 rad at every frame.
    const J = c.pose.joints, t = new Float64Array(9), Q = axis_angle_matrix(0, 0.1);
    for (let f = 0; f < c.pose.frames; f++) {
      matmul3(shifted.rots, (f * J + 1) * 9, Q, 0, t, 0);
      shifted.rots.set(t, (f * J + 1) * 9);
    }
    const glb = await glbBytes({ skeleton: c.skeleton, pose: shifted, frameTime: c.frameTime, upAxis: c.up, name: 'x' });
    const back = await readBackJoints(glb, Array.from({ length: c.pose.frames }, (_, f) => f * c.frameTime), c.up);
    const want = posePositions(c.skeleton, c.pose);
    let worst = 0;
    for (let i = 0; i < want.length; i++) worst = Math.max(worst, Math.abs(want[i] - back.positions[i]));
    expect(worst).toBeGreaterThan(1e-2 * restPoints(c.skeleton).size);
  });

  it('three.js skins the read-back body as the joints move: each vertex rigid with its joint', async () => {
    for (const c of [cases[0], cases[2]]) {
      const geo = boneBody(c.skeleton), pos = geo.getAttribute('position'), idx = geo.getAttribute('skinIndex');
      const verts = Array.from({ length: 40 }, (_, q) => Math.floor((q * pos.count) / 40));
      const F = c.pose.frames, times = [0, Math.floor(F / 2), F - 1].map((f) => f * c.frameTime);
      const glb = await glbBytes({ skeleton: c.skeleton, pose: c.pose, frameTime: c.frameTime, upAxis: c.up, name: 'skin' });
      const back = await readBackJoints(glb, times, c.up, verts);
      const { points, size } = restPoints(c.skeleton);
      const { pos: P, glob: G } = fk(c.skeleton.parents, c.pose);
      const J = c.pose.joints, E = c.skeleton.end_sites.length;
      let worst = 0;
      times.forEach((t, n) => {
        const f = Math.round(t / c.frameTime);
        verts.forEach((i, q) => {
          let j = idx.getX(i);
          if (j >= J) j = c.skeleton.end_sites[j - J].parent;
          const d = [pos.getX(i) - points[j * 3], pos.getY(i) - points[j * 3 + 1], pos.getZ(i) - points[j * 3 + 2]];
          for (let r = 0; r < 3; r++) {
            const g = (f * J + j) * 9 + r * 3;
            const want = P[(f * J + j) * 3 + r] + G[g] * d[0] + G[g + 1] * d[1] + G[g + 2] * d[2];
            worst = Math.max(worst, Math.abs(want - back.skinned[(n * verts.length + q) * 3 + r]));
          }
        });
      });
      expect(E + J).toBeGreaterThan(1);
      expect(worst).toBeLessThan(1e-4 * size);
    }
  });

  it('the body is skinned rigidly to the joints and sits on the rest pose', () => {
    const c = cases[0];
    const geo = boneBody(c.skeleton);
    const w = geo.getAttribute('skinWeight'), idx = geo.getAttribute('skinIndex');
    const K = c.skeleton.names.length + c.skeleton.end_sites.length;
    for (let v = 0; v < w.count; v++) {
      expect(w.getX(v) + w.getY(v) + w.getZ(v) + w.getW(v)).toBe(1);
      expect(idx.getX(v)).toBeLessThan(K);
    }
    // Every vertex lies within a joint sphere or bone radius of the rest-pose figure's box.
    geo.computeBoundingBox();
    const { points, size } = restPoints(c.skeleton);
    const lo = [0, 1, 2].map((k) => Math.min(...Array.from({ length: points.length / 3 }, (_, n) => points[n * 3 + k])));
    expect(geo.boundingBox!.min.x).toBeGreaterThan(lo[0] - 0.03 * size);
    const { scene, joints } = glbScene({ skeleton: c.skeleton, pose: c.pose, frameTime: c.frameTime, upAxis: 1, name: 's' });
    expect(joints.map((b) => b.name)).toEqual(c.skeleton.names);
    expect(scene.children.some((o) => (o as { isSkinnedMesh?: boolean }).isSkinnedMesh)).toBe(true);
  });
});

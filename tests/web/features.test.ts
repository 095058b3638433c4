import { describe, expect, it } from 'vitest';
import { decode, endSitePositions, fk, fkFrame, posePositions, type LocalPose, type Manifest } from '../../web/src/core';
import { expectClose, flat, goldenSuite } from './util';

describe('decode: conventions in closed form', () => {
  // One root joint, Z up, 6D; the root walks 1 unit forward per frame and turns a quarter turn
  // per frame toward side = up x forward0 = -X.
  const skeleton = { names: ['Root'], parents: [-1], offsets: [[0, 0, 0]], channels: [['Xposition', 'Yposition', 'Zposition', 'Zrotation', 'Xrotation', 'Yrotation']], end_sites: [] } as any;
  const slices = [
    { name: 'root_height', kind: 'root_height', offset: 0, size: 1, joint: 0 },
    { name: 'root_velocity', kind: 'root_velocity', offset: 1, size: 2, joint: 0 },
    { name: 'yaw_rate', kind: 'yaw_rate', offset: 3, size: 1, joint: 0 },
    { name: 'root_rotation', kind: 'root_rotation', offset: 4, size: 6, joint: 0 },
  ];
  const features = { representation: '6d', root_encoding: 'heading', up_axis: 2, heading_axis: [0, 1, 0], slices, static_positions: [], ground_height: 0, contact_threshold: 0, num_channels: 10 } as any;
  const L = 4;
  const x = new Float64Array(10 * L);
  for (let i = 0; i < L; i++) {
    x[i] = 7; // height along Z
    x[2 * L + i] = 1; // forward
    x[3 * L + i] = Math.PI / 2; // yaw rate
    x[4 * L + i] = 1; x[8 * L + i] = 1; // identity tilt: columns (1,0,0), (0,1,0)
  }
  it('integrates the planar path in the heading frame and keeps the height', () => {
    const pose = decode({ skeleton, features }, x, L, { position: [5, 6, 100], yaw: 0 });
    const root = Array.from({ length: L }, (_, f) => Array.from(pose.trans.subarray(f * 3, f * 3 + 3))).flat();
    expectClose(root, [5, 6, 7, 5, 7, 7, 4, 7, 7, 4, 6, 7], 1e-12, 'root path');
    // Frame 1 faces -X: its rotation is a quarter turn about Z.
    expectClose(pose.rots.subarray(9, 18), [0, -1, 0, 1, 0, 0, 0, 0, 1], 1e-12, 'heading at frame 1');
  });
});

goldenSuite('fk.json', (doc) => {
  const skel = doc.skeleton as Manifest['skeleton'];
  const trans = Float64Array.from(flat(doc.trans)), rots = Float64Array.from(flat(doc.rots));
  const F = doc.trans.length, J = skel.names.length;
  const pose: LocalPose = { frames: F, joints: J, trans, rots };

  it('fk: positions and global rotations', () => {
    const { pos, glob } = fk(skel.parents, pose);
    expectClose(pos, flat(doc.positions), 1e-9, 'positions');
    expectClose(glob, flat(doc.global_rotations), 1e-9, 'global rotations');
  });

  it('End Site positions', () => {
    const { pos, glob } = fk(skel.parents, pose);
    expectClose(endSitePositions(skel.end_sites, pos, glob, F, J), flat(doc.end_site_positions), 1e-9, 'end sites');
  });

  it('fkFrame writes one frame at the given offsets and leaves the rest alone', () => {
    const outPos = new Float64Array(2 + J * 3).fill(-7), outRot = new Float64Array(3 + J * 9).fill(-7);
    fkFrame(skel.parents, pose, 2, outPos, outRot, 2, 3);
    expectClose(outPos.subarray(2), flat(doc.positions[2]), 1e-9, 'frame 2 positions');
    expectClose(outRot.subarray(3), flat(doc.global_rotations[2]), 1e-9, 'frame 2 rotations');
    expect([...outPos.subarray(0, 2), ...outRot.subarray(0, 3)]).toEqual([-7, -7, -7, -7, -7]);
    // Float32 outputs (three.js buffers) get the same numbers, rounded.
    const p32 = new Float32Array(J * 3), r32 = new Float32Array(J * 9);
    fkFrame(skel.parents, pose, 2, p32, r32);
    expectClose(p32, flat(doc.positions[2]), 1e-4, 'float32 positions');
  });
});

goldenSuite('features.json', (doc) => {
  const skel = doc.skeleton as Manifest['skeleton'];
  it('has the three layouts', () => {
    expect(doc.cases.map((c: any) => `${c.representation}/${c.root_encoding}`)).toEqual(['6d/heading', 'quaternion/heading', 'euler/world']);
  });
  for (const c of doc.cases as any[]) {
    describe(`${c.representation} / ${c.root_encoding}`, () => {
      const m = { skeleton: skel, features: c.features };
      const L = c.x[0].length;
      const x = Float64Array.from(flat(c.x));

      it('decode with the clip start reproduces the local pose', () => {
        const pose = decode(m, x, L, c.start);
        expect([pose.frames, pose.joints]).toEqual([L, skel.names.length]);
        expectClose(pose.trans, flat(c.decoded_trans), 1e-8, 'trans');
        expectClose(pose.rots, flat(c.decoded_rots), 1e-9, 'rots');
      });

      it('decode is lossless: FK matches the original clip', () => {
        expectClose(posePositions(skel, decode(m, x, L, c.start)), flat(c.fk_positions), 1e-6, 'positions');
      });

      it('decode without a start begins at the origin with yaw 0', () => {
        const pose = decode(m, x, L);
        expectClose(pose.trans, flat(c.decoded_origin_trans), 1e-8, 'trans');
        expectClose(pose.rots, flat(c.decoded_origin_rots), 1e-9, 'rots');
        expectClose(fk(skel.parents, pose).pos, flat(c.decoded_origin_positions), 1e-6, 'positions');
      });

      it('rejects features of the wrong size', () => {
        expect(() => decode(m, x.subarray(1), L)).toThrow(/num_channels \* frames/);
      });
    });
  }
});

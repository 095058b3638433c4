import { describe, expect, it } from 'vitest';
import { axis_angle_matrix, fk, localPoseFromBvh, matmul3, parseBvh, type LocalPose, type Manifest } from '../../web/src/core';
import { agentBvh, bakePlacement, crowdZip, placementsJson, type AgentSpec, type ExportAgent } from '../../web/src/export/crowd';
import { Poser } from '../../web/src/view/poser';
import { unzipSync } from 'fflate';

/** A three-joint test skeleton (root + two), Y-up or Z-up, and a small moving pose on it. */
function setup(up: 1 | 2): { m: Manifest; pose: LocalPose } {
  const skeleton = {
    names: ['Root', 'Mid', 'Tip'], parents: [-1, 0, 1], offsets: [[0, 0, 0], [0, 5, 1], [2, 3, 0]],
    channels: [['Xposition', 'Yposition', 'Zposition', 'Zrotation', 'Xrotation', 'Yrotation'], ['Zrotation', 'Xrotation', 'Yrotation'], ['Zrotation', 'Xrotation', 'Yrotation']],
    end_sites: [{ parent: 2, offset: [0, 1, 0] }],
  } as Manifest['skeleton'];
  const m = { name: 'test model', skeleton, frame_time: 0.1, features: { up_axis: up } } as unknown as Manifest;
  const F = 6, J = 3, trans = new Float64Array(F * J * 3), rots = new Float64Array(F * J * 9);
  const tmp = new Float64Array(9);
  for (let f = 0; f < F; f++) {
    for (let j = 0; j < J; j++) {
      trans.set(skeleton.offsets[j], (f * J + j) * 3);
      axis_angle_matrix(0, 0.1 * f + j, tmp);
      matmul3(axis_angle_matrix(up, 0.2 * f - j), 0, tmp, 0, rots, (f * J + j) * 9);
    }
    trans[f * J * 3] = 1.5 * f; trans[f * J * 3 + 1] = 4 + 0.1 * f; trans[f * J * 3 + 2] = -0.5 * f;
  }
  return { m, pose: { frames: F, joints: J, trans, rots } };
}

const spec = (index: number): AgentSpec => ({ index, seed: 3, variant: index, frames: 6, steps: 8, loop: false, closeness: 0 });

describe('crowd export', () => {
  for (const up of [1, 2] as const) {
    it(`the baked BVH (up axis ${up}) has the placement in its root and matches what the crowd view draws`, () => {
      const { m, pose } = setup(up);
      const agent: ExportAgent = { spec: spec(0), pose, cycle: null, placement: { a: 30, b: -12, heading: 2.1 } };
      const parsed = parseBvh(agentBvh(m, agent), 'agent.bvh');
      expect(parsed.skeleton.names).toEqual(m.skeleton.names);
      expect(parsed.skeleton.parents).toEqual(m.skeleton.parents);
      expect(parsed.frames).toBe(6);
      const back = localPoseFromBvh(parsed.skeleton, parsed.data, parsed.frames);
      const { pos } = fk(m.skeleton.parents, back);
      // The crowd view's positions of the same agent at each frame time.
      const poser = new Poser(m.skeleton.parents, m.skeleton.end_sites, up, m.frame_time);
      const pts = new Float64Array(4 * 3);
      for (let f = 0; f < 5; f++) {
        poser.pose({ ...agent, t0: 0 }, f * m.frame_time + 1e-9, pts);
        for (let k = 0; k < 9; k++) expect(pos[f * 9 + k]).toBeCloseTo(pts[k], 4);
      }
      // Height is untouched; frame 0's root lands on the placement.
      const [ia, ib] = up === 1 ? [2, 0] : [0, 1];
      const c = Math.cos(2.1), s = Math.sin(2.1), a0 = pose.trans[ia], b0 = pose.trans[ib];
      expect(back.trans[ia]).toBeCloseTo(c * a0 - s * b0 + 30, 5);
      expect(back.trans[ib]).toBeCloseTo(s * a0 + c * b0 - 12, 5);
      expect(back.trans[up]).toBeCloseTo(pose.trans[up], 5);
    });
  }

  it('bakePlacement with no turn and no move is the identity and leaves the input untouched', () => {
    const { pose } = setup(1);
    const before = pose.trans.slice();
    const same = bakePlacement(pose, 1, { a: 0, b: 0, heading: 0 });
    const plain = (a: Float64Array) => Array.from(a, (v) => v + 0); // -0 and 0 alike
    expect(plain(same.trans)).toEqual(plain(before));
    expect(plain(same.rots)).toEqual(plain(pose.rots));
    bakePlacement(pose, 1, { a: 5, b: 5, heading: 1 });
    expect(Array.from(pose.trans)).toEqual(Array.from(before));
  });

  it('the crowd zip holds one BVH per agent in index order and placements.json', () => {
    const { m, pose } = setup(1);
    const agents: ExportAgent[] = [2, 0, 1].map((i) => ({ spec: spec(i), pose, cycle: i === 1 ? { yaw: 0.5, da: 1, db: 2 } : null, placement: { a: i * 10, b: 0, heading: i } }));
    const entries = Object.entries(unzipSync(crowdZip(m, agents, 12))).map(([name, data]) => ({ name, data }));
    expect(entries.map((e) => e.name)).toEqual([
      'test_model_agent00_seed3_v0_0.6s.bvh', 'test_model_agent01_seed3_v1_0.6s.bvh', 'test_model_agent02_seed3_v2_0.6s.bvh', 'placements.json']);
    const dec = new TextDecoder();
    for (const e of entries.slice(0, 3)) expect(parseBvh(dec.decode(e.data), e.name).skeleton.names).toEqual(m.skeleton.names);
    const json = JSON.parse(dec.decode(entries[3].data));
    expect(json).toEqual(JSON.parse(JSON.stringify(placementsJson(m, [...agents].sort((x, y) => x.spec.index - y.spec.index), 12))));
    expect(json.agents[2].position).toEqual([0, 0, 20]);
    expect(json.agents[1].cycle.turn_degrees).toBeCloseTo(0.5 * 180 / Math.PI, 5);
    expect(json.agents.map((g: { file: string }) => g.file)).toEqual(entries.slice(0, 3).map((e) => e.name));
    expect(json.agents.map((g: { direction: unknown }) => g.direction)).toEqual([{ kind: 'mill' }, { kind: 'mill' }, { kind: 'mill' }]);
  });

  it('placements.json says where each agent was sent: a common heading in degrees, a target on the ground (a, b on the ground axes, as position)', () => {
    const { m, pose } = setup(1);
    const sent = (i: number, direction: AgentSpec['direction']): ExportAgent =>
      ({ spec: { ...spec(i), direction }, pose, cycle: null, placement: { a: 0, b: 0, heading: 0 } });
    const json = placementsJson(m, [sent(0, { kind: 'heading', heading: Math.PI / 2 }), sent(1, { kind: 'target', a: 3, b: -4 }),
      sent(2, { kind: 'mill' })], 3) as { agents: { direction: unknown }[] };
    expect(json.agents.map((g) => g.direction)).toEqual([
      { kind: 'heading', heading_degrees: 90 }, { kind: 'target', target: [-4, 0, 3] }, { kind: 'mill' }]);
  });
});

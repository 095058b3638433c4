/**
 * Crowd export: each agent as a BVH on the training skeleton with its placement baked into the
 * root (frame 0 at its spot on the ground, turned to its heading), and the whole crowd as one
 * compressed zip of those files plus placements.json describing every agent.
 *
 * Baking: the placement is a rigid motion of the ground plane (turn about the up axis, then a
 * ground offset); applied to the root's translation and rotation of every frame, it moves the
 * whole skeleton, since every other joint is relative to the root. The height is unchanged.
 */
import { axis_angle_matrix, groundIndices, matmul3, sampleSeed, writeBvh } from '../core/index';
import type { Cycle, LocalPose, Manifest, Placement } from '../core/index';
import { zipFiles, type ZipEntry } from './zip';

/** How one agent of a crowd was generated: what its file name and placements.json record. */
export interface AgentSpec {
  /** Slot in the crowd, 0..N-1. */
  index: number;
  /** User seed S and variant b: the agent's sample seed is sampleSeed(S, b). */
  seed: number;
  variant: number;
  frames: number;
  steps: number;
  loop: boolean;
  /** 0 = fully new (pure noise) .. 1 = almost the original clip (SDEdit start). */
  closeness: number;
}

export interface ExportAgent {
  spec: AgentSpec;
  pose: LocalPose;
  cycle: Cycle | null;
  placement: Placement;
}

/** A copy of `pose` with its root turned by p.heading about the up axis and moved by (p.a, p.b) on the ground. */
export function bakePlacement(pose: LocalPose, up: 1 | 2, p: Placement): LocalPose {
  const J = pose.joints, trans = pose.trans.slice(), rots = pose.rots.slice();
  const [ia, ib] = groundIndices(up);
  const Q = axis_angle_matrix(up, p.heading), tmp = new Float64Array(9);
  const c = Math.cos(p.heading), s = Math.sin(p.heading);
  for (let f = 0; f < pose.frames; f++) {
    const t = f * J * 3, r = f * J * 9;
    const a = trans[t + ia], b = trans[t + ib];
    trans[t + ia] = c * a - s * b + p.a;
    trans[t + ib] = s * a + c * b + p.b;
    matmul3(Q, 0, rots, r, tmp, 0);
    rots.set(tmp, r);
  }
  return { frames: pose.frames, joints: J, trans, rots };
}

function safeName(s: string): string {
  return s.replace(/[^A-Za-z0-9_-]+/g, '_') || 'model';
}

/** "spider_agent007_seed1_v7_10.3s.bvh" (the index padded to the crowd's digits). */
export function agentFileName(model: string, spec: AgentSpec, frameTime: number, crowdSize: number): string {
  const digits = String(Math.max(1, crowdSize - 1)).length;
  const sec = (spec.frames * frameTime).toFixed(1);
  return `${safeName(model)}_agent${String(spec.index).padStart(digits, '0')}_seed${spec.seed}_v${spec.variant}_${sec}s${spec.loop ? '_loop' : ''}.bvh`;
}

/** BVH text of one agent with its placement baked in. */
export function agentBvh(m: Manifest, agent: ExportAgent): string {
  return writeBvh(m.skeleton, bakePlacement(agent.pose, m.features.up_axis, agent.placement), m.frame_time);
}

/** placements.json: what each file of the zip is and where its agent stands. */
export function placementsJson(m: Manifest, agents: ExportAgent[], crowdSize: number): object {
  const up = m.features.up_axis, [ia, ib] = groundIndices(up);
  return {
    format: 'herd-crowd',
    version: 1,
    model: m.name,
    frame_time: m.frame_time,
    up_axis: up,
    ground_axes: [ia, ib],
    note: 'position: the root of frame 0 on the ground (file units, the up coordinate 0); heading: turn about the up axis, ' +
      'counter-clockwise from ground axis a to b (degrees); both are already baked into each BVH root. cycle: for a ' +
      'seamless loop, the turn (degrees) and ground move of the root from one repetition to the next, in the agent\'s own frame.',
    agents: agents.map((g) => {
      const pos = [0, 0, 0];
      pos[ia] = g.placement.a;
      pos[ib] = g.placement.b;
      return {
        index: g.spec.index,
        file: agentFileName(m.name, g.spec, m.frame_time, crowdSize),
        seed: g.spec.seed,
        variant: g.spec.variant,
        sample_seed: sampleSeed(g.spec.seed, g.spec.variant),
        frames: g.spec.frames,
        seconds: Number((g.spec.frames * m.frame_time).toFixed(6)),
        steps: g.spec.steps,
        loop: g.spec.loop,
        closeness: g.spec.closeness,
        position: pos,
        heading_degrees: Number((g.placement.heading * 180 / Math.PI).toFixed(6)),
        cycle: g.cycle ? { turn_degrees: Number((g.cycle.yaw * 180 / Math.PI).toFixed(6)), move: [g.cycle.da, g.cycle.db] } : null,
      };
    }),
  };
}

/** The zip of the whole crowd: one BVH per agent (in index order) and placements.json. */
export function crowdZip(m: Manifest, agents: ExportAgent[], crowdSize: number, date?: Date): Uint8Array {
  const enc = new TextEncoder();
  const sorted = [...agents].sort((x, y) => x.spec.index - y.spec.index);
  const entries: ZipEntry[] = sorted.map((g) => ({ name: agentFileName(m.name, g.spec, m.frame_time, crowdSize), data: enc.encode(agentBvh(m, g)) }));
  entries.push({ name: 'placements.json', data: enc.encode(JSON.stringify(placementsJson(m, sorted, crowdSize), null, 1) + '\n') });
  return zipFiles(entries, date);
}

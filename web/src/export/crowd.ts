/**
 * Crowd export: each agent as a BVH on the training skeleton with its placement baked into the
 * root (frame 0 at its spot on the ground, turned to its heading), and the whole crowd as one
 * compressed zip of those files plus placements.json describing every agent. The export options
 * (core exportOptions.ts: frame rate, in place) apply to each agent's own motion before its
 * placement is baked in, so an agent in place stays on its spot; export/crowdGlb.ts writes the same
 * zip with one GLB per agent.
 *
 * Baking: the placement is a rigid motion of the ground plane (turn about the up axis, then a
 * ground offset); applied to the root's translation and rotation of every frame, it moves the
 * whole skeleton, since every other joint is relative to the root. The height is unchanged.
 */
import { axis_angle_matrix, DEFAULT_EXPORT, exportFrameTime, groundIndices, matmul3, sampleSeed, writeBvh } from '../core/index';
import type { Cycle, ExportOptions, LocalPose, Manifest, Placement } from '../core/index';
import { exportedPose, taggedName } from './download';
import { zipFiles, type ZipEntry } from './zip';

/** Where the crowd was sent (the crowd page's Direction): "mill" leaves each motion as the model
 *  makes it; "heading" (radians, about the up axis from ground axis a towards b) and "target"
 *  (a ground point, file units) make every agent walk a straight line that way. */
export type Direction = { kind: 'mill' } | { kind: 'heading'; heading: number } | { kind: 'target'; a: number; b: number };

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
  /** Takes drawn, the one that shows most of the clip kept (core/takes.ts); absent: 1. */
  takes?: number;
  /** Where the agent was sent; absent: milling. */
  direction?: Direction;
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

/**
 * "spider_agent007_seed1_v7_10.3s.bvh" (the index padded to the crowd's digits; frameTime the
 * generated motion's), with the export options' tag ("_30fps_inplace") before the extension.
 */
export function agentFileName(model: string, spec: AgentSpec, frameTime: number, crowdSize: number, ext: 'bvh' | 'glb' = 'bvh', opts: ExportOptions = DEFAULT_EXPORT): string {
  const digits = String(Math.max(1, crowdSize - 1)).length;
  const sec = (spec.frames * frameTime).toFixed(1);
  return taggedName(`${safeName(model)}_agent${String(spec.index).padStart(digits, '0')}_seed${spec.seed}_v${spec.variant}_${sec}s${spec.loop ? '_loop' : ''}.${ext}`, opts);
}

/** One agent's motion as exported: the options applied to its own motion, then its placement baked in; seconds per frame. */
export function agentExportPose(m: Manifest, agent: ExportAgent, opts: ExportOptions = DEFAULT_EXPORT): { pose: LocalPose; frameTime: number } {
  const out = exportedPose(m, agent.pose, opts);
  return { pose: bakePlacement(out.pose, m.features.up_axis, agent.placement), frameTime: out.frameTime };
}

/** BVH text of one agent with its placement baked in. */
export function agentBvh(m: Manifest, agent: ExportAgent, opts: ExportOptions = DEFAULT_EXPORT): string {
  const { pose, frameTime } = agentExportPose(m, agent, opts);
  return writeBvh(m.skeleton, pose, frameTime);
}

/** An agent's direction as placements.json writes it: {kind: "mill"}, {kind: "heading",
 *  heading_degrees} or {kind: "target", target: [x, y, z]} (the up coordinate 0). */
function directionJson(d: Direction | undefined, ia: number, ib: number): object {
  if (!d || d.kind === 'mill') return { kind: 'mill' };
  if (d.kind === 'heading') return { kind: 'heading', heading_degrees: Number((d.heading * 180 / Math.PI).toFixed(6)) };
  const target = [0, 0, 0];
  target[ia] = d.a;
  target[ib] = d.b;
  return { kind: 'target', target };
}

/** placements.json: what each file of the zip is and where its agent stands; frame_time and frames are the files'. */
export function placementsJson(m: Manifest, agents: ExportAgent[], crowdSize: number, ext: 'bvh' | 'glb' = 'bvh', opts: ExportOptions = DEFAULT_EXPORT): object {
  const up = m.features.up_axis, [ia, ib] = groundIndices(up);
  const ft = exportFrameTime(opts, m.frame_time);
  return {
    format: 'herd-crowd',
    version: 1,
    model: m.name,
    frame_time: ft,
    export: { format: ext, fps: opts.fps === 'clip' ? 1 / m.frame_time : opts.fps, in_place: opts.inPlace, heading: opts.inPlace ? opts.heading : 'keep' },
    up_axis: up,
    ground_axes: [ia, ib],
    note: 'position: the root of frame 0 on the ground (file units, the up coordinate 0); heading: turn about the up axis, ' +
      'counter-clockwise from ground axis a to b (degrees); both are already baked into each BVH root. cycle: for a ' +
      'seamless loop, the turn (degrees) and ground move of the root from one repetition to the next, in the agent\'s own frame. ' +
      'direction: where the agent was sent when generated (mill: as the model makes it; heading: walking that way, degrees; ' +
      'target: walking toward that ground point).',
    agents: agents.map((g) => {
      const pos = [0, 0, 0];
      pos[ia] = g.placement.a;
      pos[ib] = g.placement.b;
      return {
        index: g.spec.index,
        file: agentFileName(m.name, g.spec, m.frame_time, crowdSize, ext, opts),
        seed: g.spec.seed,
        variant: g.spec.variant,
        sample_seed: sampleSeed(g.spec.seed, g.spec.variant),
        frames: opts.fps === 'clip' ? g.spec.frames : Math.round((g.spec.frames - 1) * m.frame_time / ft) + 1,
        seconds: Number((g.spec.frames * m.frame_time).toFixed(6)),
        steps: g.spec.steps,
        loop: g.spec.loop,
        closeness: g.spec.closeness,
        position: pos,
        heading_degrees: Number((g.placement.heading * 180 / Math.PI).toFixed(6)),
        direction: directionJson(g.spec.direction, ia, ib),
        // In place the files' repetitions do not move on the ground (and with no turning, do not turn).
        cycle: g.cycle ? {
          turn_degrees: opts.inPlace && opts.heading === 'remove' ? 0 : Number((g.cycle.yaw * 180 / Math.PI).toFixed(6)),
          move: opts.inPlace ? [0, 0] : [g.cycle.da, g.cycle.db],
        } : null,
      };
    }),
  };
}

/** The agents in index order. */
export function byIndex(agents: ExportAgent[]): ExportAgent[] {
  return [...agents].sort((x, y) => x.spec.index - y.spec.index);
}

/** The zip of `files` (one per agent, in index order) and the placements.json that describes them. */
export function agentsZip(m: Manifest, sorted: ExportAgent[], files: Uint8Array[], crowdSize: number, ext: 'bvh' | 'glb', opts: ExportOptions, date?: Date): Uint8Array {
  const enc = new TextEncoder();
  const entries: ZipEntry[] = sorted.map((g, i) => ({ name: agentFileName(m.name, g.spec, m.frame_time, crowdSize, ext, opts), data: files[i] }));
  entries.push({ name: 'placements.json', data: enc.encode(JSON.stringify(placementsJson(m, sorted, crowdSize, ext, opts), null, 1) + '\n') });
  return zipFiles(entries, date);
}

/** The zip of the whole crowd: one BVH per agent (in index order) and placements.json. */
export function crowdZip(m: Manifest, agents: ExportAgent[], crowdSize: number, date?: Date, opts: ExportOptions = DEFAULT_EXPORT): Uint8Array {
  const enc = new TextEncoder(), sorted = byIndex(agents);
  return agentsZip(m, sorted, sorted.map((g) => enc.encode(agentBvh(m, g, opts))), crowdSize, 'bvh', opts, date);
}

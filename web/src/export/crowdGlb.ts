/**
 * The crowd as GLB: one GLB per agent (export/gltf.ts) with the export options applied to its own
 * motion and its placement baked into the root, zipped with the same placements.json as the BVH
 * zip (export/crowd.ts). One file per agent rather than one scene of every agent: each agent is
 * its own character with its own animation of its own length, which a game engine imports as
 * one clip per file, and any one of them can be taken alone.
 */
import type { ExportOptions, Manifest } from '../core/index';
import { agentExportPose, agentFileName, agentsZip, byIndex, type ExportAgent } from './crowd';
import { glbBytes } from './gltf';

/** The GLB of one agent, named (scene, armature and animation) after its file. */
export async function agentGlb(m: Manifest, agent: ExportAgent, crowdSize: number, opts: ExportOptions): Promise<ArrayBuffer> {
  const { pose, frameTime } = agentExportPose(m, agent, opts);
  const name = agentFileName(m.name, agent.spec, m.frame_time, crowdSize, 'glb', opts).replace(/\.glb$/, '');
  return glbBytes({ skeleton: m.skeleton, pose, frameTime, upAxis: m.features.up_axis, name });
}

/** The zip of the whole crowd as GLB files (in index order) and placements.json. */
export async function crowdGlbZip(m: Manifest, agents: ExportAgent[], crowdSize: number, opts: ExportOptions, date?: Date): Promise<Uint8Array> {
  const sorted = byIndex(agents), files: Uint8Array[] = [];
  for (const g of sorted) files.push(new Uint8Array(await agentGlb(m, g, crowdSize, opts)));
  return agentsZip(m, sorted, files, crowdSize, 'glb', opts, date);
}

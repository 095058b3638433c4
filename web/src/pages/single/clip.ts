/**
 * The single view's training clip, as the actor drawn beside the variations: its normalized
 * features (clip.f32) decoded at the clip's start, or else its BVH (clip.bvh), which must have the
 * manifest's hierarchy. A file that does not fit is a ModelFileError naming it.
 */
import { BVHError, decode, denormalize, localPoseFromBvh, parseBvh } from '../../core/index';
import type { LocalPose, Manifest } from '../../core/index';
import { ModelFileError, type ModelFiles } from '../../runtime/models';
import { rigPositions, type Rig } from '../../view/rig';
import type { Actor } from '../../view/viewer';

const CLIP_COLOR = '#b0b6c2';

/** The training clip's actor with its pose (the feet's reference for "Lock feet"), or null when the folder has neither clip.f32 nor clip.bvh. */
export function clipActor(m: Manifest, rig: Rig, files: ModelFiles): (Actor & { pose: LocalPose }) | null {
  const label = `training clip (${m.training.source_file})`;
  const z = files.clipFeatures;
  if (z) {
    const C = m.features.num_channels, L = m.training.clip_frames;
    if (z.length !== C * L) {
      throw new ModelFileError('the training clip features do not fit the manifest', [
        `${m.clip?.features ?? 'clip.f32'}: has ${z.length} float32 values, the manifest says ${C} channels x ${L} frames = ${C * L}`]);
    }
    const pose = decode(m, denormalize(m, z, 1, L), L, m.start);
    return { label, color: CLIP_COLOR, positions: rigPositions(rig, pose), frames: L, pose };
  }
  if (files.clipBvh === null) return null;
  const source = files.clipBvhName ?? m.clip?.bvh ?? 'clip.bvh';
  let bvh;
  try {
    bvh = parseBvh(files.clipBvh, source);
  } catch (e) {
    if (e instanceof BVHError) throw new ModelFileError(`${source} is not a valid BVH file`, [e.message]);
    throw e;
  }
  const a = bvh.skeleton.names, b = m.skeleton.names;
  if (a.length !== b.length || a.some((n, j) => n !== b[j])) {
    throw new ModelFileError(`${source} is not the manifest's skeleton`, [
      `${source}: has ${a.length} joints (${a.slice(0, 3).join(', ')}…), the manifest's skeleton has ${b.length} (${b.slice(0, 3).join(', ')}…)`]);
  }
  const pose = localPoseFromBvh(m.skeleton, bvh.data, bvh.frames);
  return { label, color: CLIP_COLOR, positions: rigPositions(rig, pose), frames: bvh.frames, pose };
}

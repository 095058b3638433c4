/**
 * GLB export of one motion with three.js's own GLTFExporter (binary glTF 2.0).
 *
 * The file holds one scene, <name>, of two root nodes:
 *   <name>                 the armature; for a Z-up clip it turns Z-up into glTF's Y-up (-90 degrees about X)
 *     <root joint> ...     one node per BVH joint, named exactly as in the BVH, in its hierarchy, each
 *                          at its OFFSET; an End Site is a leaf node "<joint>_End" at its offset
 *   <name>_body            the stick figure (export/gltfBody.ts) skinned to those nodes (a root
 *                          node, as glTF wants of a skinned mesh)
 * and one animation named <name>: at every frame k (time k * frameTime seconds, LINEAR), the
 * translation of the root and of every joint with position channels, and the rotation of every
 * joint. The skin's joints are the J joints in BVH order, then the E End Sites. Units are the
 * clip's (a BVH in centimetres stays in centimetres); nothing is scaled.
 *
 * GLTFExporter reads the merged buffers with FileReader, so this runs in a browser or a worker
 * (the vitest suite gives node a FileReader).
 */
import * as THREE from 'three';
import { GLTFExporter } from 'three/examples/jsm/exporters/GLTFExporter.js';
import { matrix_to_quat, quat_continuous } from '../core/index';
import type { ExportOptions, LocalPose, Manifest, Skeleton } from '../core/index';
import { exportedPose } from './download';
import { boneBody } from './gltfBody';

export interface GlbMotion {
  skeleton: Skeleton;
  /** (F, J) local transforms, file units. */
  pose: LocalPose;
  /** Seconds per frame of `pose`. */
  frameTime: number;
  /** 1: Y is up; 2: Z is up. */
  upAxis: 1 | 2;
  /** The scene's, the animation's and (with "_body") the mesh's name. */
  name: string;
  /** CSS colour of the body; default a neutral grey. */
  color?: string;
}

/** The joint nodes' and End Sites' scene, its skinned body and the animation, before export. */
export function glbScene(m: GlbMotion): { scene: THREE.Scene; joints: THREE.Bone[]; clip: THREE.AnimationClip } {
  const sk = m.skeleton, J = sk.names.length, F = m.pose.frames;
  if (m.pose.joints !== J) throw new Error(`the pose has ${m.pose.joints} joints, the skeleton ${J}`);
  if (!(F >= 1)) throw new Error('a motion to export has at least one frame');
  const scene = new THREE.Scene(), armature = new THREE.Group();
  scene.name = armature.name = m.name;
  scene.add(armature);
  const joints = sk.names.map((name, j) => {
    const b = new THREE.Bone();
    b.name = name;
    b.position.fromArray(sk.offsets[j]);
    return b;
  });
  joints.forEach((b, j) => (sk.parents[j] < 0 ? armature : joints[sk.parents[j]]).add(b));
  const ends = sk.end_sites.map((e) => {
    const b = new THREE.Bone();
    b.name = `${sk.names[e.parent]}_End`;
    b.position.fromArray(e.offset);
    joints[e.parent].add(b);
    return b;
  });
  const body = new THREE.SkinnedMesh(boneBody(sk), new THREE.MeshStandardMaterial({ color: m.color ?? '#b8b8b8', roughness: 0.55, metalness: 0.05 }));
  body.name = `${m.name}_body`;
  scene.add(body);
  // Bind in the rest pose with the group untransformed: the inverse bind matrices are then the rest pose's, in file axes.
  scene.updateMatrixWorld(true);
  body.bind(new THREE.Skeleton([...joints, ...ends]));
  if (m.upAxis === 2) armature.quaternion.setFromAxisAngle(new THREE.Vector3(1, 0, 0), -Math.PI / 2);
  scene.updateMatrixWorld(true);
  return { scene, joints, clip: motionClip(m, joints) };
}

/** The animation: per frame the root's (and position-channel joints') translation, every joint's rotation (x, y, z, w). */
function motionClip(m: GlbMotion, joints: THREE.Bone[]): THREE.AnimationClip {
  const sk = m.skeleton, J = joints.length, F = m.pose.frames;
  const times = new Float32Array(F);
  for (let f = 0; f < F; f++) times[f] = f * m.frameTime;
  const quats = matrix_to_quat(m.pose.rots); // (F, J, 4) w x y z
  const tracks: THREE.KeyframeTrack[] = [];
  const track = new Float64Array(F * 4);
  for (let j = 0; j < J; j++) {
    if (j === 0 || sk.channels[j].some((c) => c.endsWith('position'))) {
      const v = new Float32Array(F * 3);
      for (let f = 0; f < F; f++) for (let c = 0; c < 3; c++) v[f * 3 + c] = m.pose.trans[(f * J + j) * 3 + c];
      tracks.push(new THREE.VectorKeyframeTrack(`${joints[j].uuid}.position`, times, v));
    }
    for (let f = 0; f < F; f++) track.set(quats.subarray((f * J + j) * 4, (f * J + j) * 4 + 4), f * 4);
    quat_continuous(track);
    const q = new Float32Array(F * 4);
    for (let f = 0; f < F; f++) {
      q[f * 4] = track[f * 4 + 1]; q[f * 4 + 1] = track[f * 4 + 2]; q[f * 4 + 2] = track[f * 4 + 3]; q[f * 4 + 3] = track[f * 4];
    }
    tracks.push(new THREE.QuaternionKeyframeTrack(`${joints[j].uuid}.quaternion`, times, q));
  }
  return new THREE.AnimationClip(m.name, (F - 1) * m.frameTime, tracks);
}

/** The GLB file (binary glTF 2.0) of one motion; see the file comment for what it holds. */
export async function glbBytes(m: GlbMotion): Promise<ArrayBuffer> {
  const { scene, clip } = glbScene(m);
  const out = await new GLTFExporter().parseAsync(scene, { binary: true, animations: [clip], onlyVisible: false });
  if (!(out instanceof ArrayBuffer)) throw new Error('GLTFExporter returned glTF JSON where a GLB was asked for');
  return out;
}

/** "spider_seed7_10.0s.glb" from the BVH file name of the same motion. */
export function glbFileName(bvhName: string): string {
  return bvhName.replace(/\.bvh$/i, '') + '.glb';
}

/** The GLB of one motion of the model (at m.frame_time) with the export options applied, named `name`. */
export async function motionGlb(m: Manifest, pose: LocalPose, name: string, opts: ExportOptions): Promise<ArrayBuffer> {
  const out = exportedPose(m, pose, opts);
  return glbBytes({ skeleton: m.skeleton, pose: out.pose, frameTime: out.frameTime, upAxis: m.features.up_axis, name });
}

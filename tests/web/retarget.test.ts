/**
 * The user's character (view/retarget.ts, view/character.ts): bones matched to joints by name
 * through the usual prefixes and separators; a character whose bind pose has its own bone axes,
 * other units, a turned and scaled armature, a bone the skeleton lacks and a missing joint puts
 * every matched bone on its joint's FK position (within 1e-4 of the skeleton's size) at several
 * frames of the spider clip, keeps the extra bones' bind transforms; a bind pose off the rest
 * pose (legs turned down) gets world(bone) = C Wj C^-1 Bind and keeps its pose at rest; and it does the same read back
 * from a GLB through loadCharacter; files that are not characters, or match no joint, are refused
 * with a message naming them. The committed fixtures are what scripts/make-character-fixture.mjs
 * writes.
 */
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as THREE from 'three';
import { clone as cloneSkinned } from 'three/examples/jsm/utils/SkeletonUtils.js';
import { describe, expect, it } from 'vitest';
import { fk, localPoseFromBvh, parseBvh, type LocalPose, type Skeleton } from '../../web/src/core';
import { characterFormat, loadCharacter } from '../../web/src/view/character';
import {
  CharacterError, bindCharacter, bindClone, matchBones, normalizeBoneName, poseCharacter, standOnSkeleton, turnName, type CharacterBinding,
} from '../../web/src/view/retarget';
import { spiderFbx } from '../fixtures/character-fbx';
import { buildCharacter, defaultOptions, staticScene, toGlb, type FixtureOptions } from '../fixtures/character-fixture';
import './glb'; // a FileReader for GLTFExporter
import { ROOT } from './util';

const CLIP = resolve(ROOT, 'web/public/models/spider/clip.bvh');
const bvh = parseBvh(readFileSync(CLIP, 'utf8'), CLIP);
const sk = bvh.skeleton;
const pose = localPoseFromBvh(sk, bvh.data, Math.min(bvh.frames, 80));
const FRAMES = [0, 7, 33, 79];

function size(s: Skeleton): number {
  const { pos } = fk(s.parents, { frames: 1, joints: s.names.length, trans: new Float64Array(s.offsets.flat()), rots: new Float64Array(s.names.flatMap(() => [1, 0, 0, 0, 1, 0, 0, 0, 1])) });
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < pos.length; i++) { lo[i % 3] = Math.min(lo[i % 3], pos[i]); hi[i % 3] = Math.max(hi[i % 3], pos[i]); }
  return Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
}
const SIZE = size(sk);

/** Stand the bound character in a file-space group and give, per joint, its bone's world position after posing frame f (null: no bone). */
function bonePositions(b: CharacterBinding, p: LocalPose, f: number): (number[] | null)[] {
  const file = new THREE.Group();
  file.add(b.root);
  standOnSkeleton(b);
  poseCharacter(b, p, f);
  file.updateMatrixWorld(true);
  return b.bones.map((bone) => (bone ? bone.getWorldPosition(new THREE.Vector3()).toArray() : null));
}

/** Largest distance, over the matched joints and FRAMES, between a bone and its joint's FK position. */
function worstMiss(b: CharacterBinding, p: LocalPose): number {
  const { pos } = fk(sk.parents, p);
  const J = sk.names.length;
  let worst = 0;
  for (const f of FRAMES) {
    bonePositions(b, p, f).forEach((q, j) => {
      if (!q) return;
      const o = (f * J + j) * 3;
      worst = Math.max(worst, Math.hypot(q[0] - pos[o], q[1] - pos[o + 1], q[2] - pos[o + 2]));
    });
  }
  return worst;
}

describe('bone names', () => {
  it('match through prefixes, case and separators, exact names first', () => {
    expect(normalizeBoneName('mixamorig:LeftUpLeg')).toBe('leftupleg');
    expect(normalizeBoneName('mixamorigLeftUpLeg')).toBe('leftupleg'); // GLTFLoader's sanitized form
    expect(normalizeBoneName('Armature|Left_Up.Leg')).toBe('leftupleg');
    expect(normalizeBoneName('Bip01 L Thigh')).toBe('lthigh');
    expect(normalizeBoneName('Bip01')).toBe('bip01'); // a name that is only a prefix stays
    const m = matchBones(['Hips', 'hips', 'mixamorig1:Spine', 'LEFT ARM', 'Tail', 'Armature|Head'], ['hips', 'Spine', 'Left_Arm', 'Head', 'Neck']);
    expect(m.boneOfJoint).toEqual([1, 2, 3, 5, -1]); // 'hips' takes the exact 'hips', not 'Hips'
    expect(m.missing).toEqual(['Neck']);
    expect(m.extra).toEqual(['Hips', 'Tail']);
  });

  it('a character whose bones match no joint, or with no skin, is refused naming the file', () => {
    const { scene } = buildCharacter(sk, { ...defaultOptions(sk), name: (_, j) => `Bone.${String(j).padStart(3, '0')}` });
    expect(() => bindCharacter(scene, sk, 1, 'bones.glb')).toThrow(CharacterError);
    expect(() => bindCharacter(scene, sk, 1, 'bones.glb')).toThrow(/none of the \d+ bones of bones\.glb matches a joint/);
    expect(() => bindCharacter(staticScene(), sk, 1, 'box.glb')).toThrow(/box\.glb is not a character: it has no skinned mesh/);
    const bone = new THREE.Bone();
    bone.name = sk.names[0];
    bone.add(new THREE.SkinnedMesh(new THREE.BufferGeometry(), new THREE.MeshBasicMaterial()));
    expect(() => bindCharacter(bone, sk, 1, 'bone root')).toThrow(/bone root: its root is a bone/);
  });
});

describe('the turns tried between the character\'s axes and the file\'s', () => {
  it('names turns by angle and axis', () => {
    const q = (x: number, y: number, z: number, deg: number) => new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(x, y, z).normalize(), (deg * Math.PI) / 180);
    expect(turnName(new THREE.Quaternion())).toBe('identity');
    expect(turnName(q(1, 0, 0, 90))).toBe('+90 about X');
    expect(turnName(q(1, 0, 0, -90))).toBe('-90 about X');
    expect(turnName(q(0, 1, 0, 180))).toBe('180 about Y');
    expect(turnName(q(0, 0, 1, 270))).toBe('-90 about Z');
    expect(turnName(q(1, 1, 1, 120))).toBe('+120 about (1, 1, 1)');
  });
});

describe('retargeting', () => {
  const cases: [string, Partial<FixtureOptions>][] = [
    ['own bone axes, other units, turned and scaled armature', {}],
    ['bones turned +90 about X against the file axes', { axes: '+90 about X', units: 0.01 }],
    ['bones turned -90 about X, unit scale, plain armature', { axes: '-90 about X', units: 1, armatureTurn: [0, 0, 0], armatureScale: 1 }],
    ['a character modelled facing another way: +90 about the up axis', { axes: '+90 about Y' }],
    ['a character modelled facing backwards: 180 about the up axis, plain armature', { axes: '180 about Y', armatureTurn: [0, 0, 0] }],
  ];
  for (const [label, over] of cases) {
    it(`puts every matched bone on its joint (${label})`, () => {
      const o = { ...defaultOptions(sk), ...over };
      const { scene } = buildCharacter(sk, o);
      const b = bindCharacter(scene, sk, 1, 'test character');
      expect(b.axes).toBe(o.axes);
      expect(b.scale).toBeCloseTo(o.units, 9);
      expect(b.misfit).toBeLessThan(1e-9);
      expect(b.missing).toEqual([sk.names[sk.names.length - 1]]);
      expect(b.extra.sort()).toEqual([`${o.name(sk.names[o.twist], o.twist)}_twist`, 'Extra_Leaf'].sort());
      expect(worstMiss(b, pose)).toBeLessThan(1e-4 * SIZE);
    });
  }

  it('fails the check when the bind orientations are ignored (the test can fail)', () => {
    const { scene } = buildCharacter(sk, defaultOptions(sk));
    const b = bindCharacter(scene, sk, 1, 'test character');
    const wrong = { ...b, bindWorld: b.bindWorld.map(() => new THREE.Quaternion()) };
    expect(worstMiss(wrong, pose)).toBeGreaterThan(0.01 * SIZE);
  });

  it('extra bones keep their bind local transforms; a fractional frame blends the two around it', () => {
    const { scene } = buildCharacter(sk, defaultOptions(sk));
    const b = bindCharacter(scene, sk, 1, 'test character');
    const extras = b.order.filter((x) => b.extra.includes(x.name));
    const bind = extras.map((x) => [x.quaternion.clone(), x.position.clone()] as const);
    const q = b.bones[2]!.quaternion.clone();
    bonePositions(b, pose, 33);
    expect(b.bones[2]!.quaternion.angleTo(q)).toBeGreaterThan(1e-3); // the matched bones did move
    extras.forEach((x, k) => {
      expect(x.quaternion.angleTo(bind[k][0])).toBeLessThan(1e-12);
      expect(x.position.distanceTo(bind[k][1])).toBeLessThan(1e-12);
    });
    const a = bonePositions(b, pose, 10)[0]!, c = bonePositions(b, pose, 11)[0]!, m = bonePositions(b, pose, 10.5)[0]!;
    m.forEach((v, k) => expect(v).toBeCloseTo((a[k] + c[k]) / 2, 9));
  });

  it('a bind pose off the rest pose (legs turned, an A-pose) keeps its offset: world(bone) = C Wj C^-1 Bind', () => {
    const o = { ...defaultOptions(sk), axes: '+90 about X' as const };
    const { scene, armature } = buildCharacter(sk, o);
    const coxae = sk.names.map((n, j) => (/Coxa$/.test(n) ? j : -1)).filter((j) => j >= 0);
    const b0 = bindCharacter(scene, sk, 1, 'test character');
    const turn = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 0, 1), 0.5);
    for (const j of coxae) b0.bones[j]!.quaternion.multiply(turn); // the legs lowered, in the bind pose itself
    const b = bindCharacter(scene, sk, 1, 'test character');
    expect(b.misfit).toBeGreaterThan(0.05); // the page says so
    const J = sk.names.length, { glob } = fk(sk.parents, pose);
    const C = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(1, 0, 0), Math.PI / 2);
    const inArmature = (bone: THREE.Object3D) => armature.getWorldQuaternion(new THREE.Quaternion()).invert().multiply(bone.getWorldQuaternion(new THREE.Quaternion()));
    const bind = b.bones.map((x) => x && inArmature(x));
    const m4 = new THREE.Matrix4();
    let worst = 0;
    for (const f of FRAMES) {
      bonePositions(b, pose, f);
      b.bones.forEach((x, j) => {
        if (!x) return;
        const g = glob.subarray((f * J + j) * 9, (f * J + j) * 9 + 9);
        m4.set(g[0], g[1], g[2], 0, g[3], g[4], g[5], 0, g[6], g[7], g[8], 0, 0, 0, 0, 1);
        const want = C.clone().multiply(new THREE.Quaternion().setFromRotationMatrix(m4)).multiply(C.clone().invert()).multiply(bind[j]!);
        worst = Math.max(worst, inArmature(x).angleTo(want));
      });
    }
    expect(worst).toBeLessThan(1e-6);
    // At the rest pose every bone keeps its bind local rotation (the lowered legs stay lowered).
    const rest: LocalPose = { frames: 1, joints: J, trans: new Float64Array(sk.offsets.flat()), rots: new Float64Array(sk.names.flatMap(() => [1, 0, 0, 0, 1, 0, 0, 0, 1])) };
    poseCharacter(b, rest, 0);
    b.order.forEach((x, i) => expect(x.quaternion.angleTo(b.bindLocal[i])).toBeLessThan(1e-6));
  });

  it('a SkeletonUtils clone poses on its own with the shared binding', () => {
    const { scene } = buildCharacter(sk, defaultOptions(sk));
    const b = bindCharacter(scene, sk, 1, 'test character');
    const c = bindClone(b, cloneSkinned(scene));
    expect(c.bones.every((x, j) => (x === null) === (b.bones[j] === null) && (!x || x !== b.bones[j]))).toBe(true);
    expect(worstMiss(c, pose)).toBeLessThan(1e-4 * SIZE);
  });
});

describe('character files', () => {
  it('a GLB read back with loadCharacter retargets the same', async () => {
    const glb = await toGlb(buildCharacter(sk, defaultOptions(sk)).scene);
    expect(characterFormat(glb, 'whatever.bin')).toBe('glb');
    const root = await loadCharacter(glb, 'fixture.glb');
    expect(root.name).toBe('fixture.glb');
    const b = bindCharacter(root, sk, 1);
    expect(b.missing).toEqual([sk.names[sk.names.length - 1]]);
    expect(worstMiss(b, pose)).toBeLessThan(1e-4 * SIZE);
  });

  it('an FBX read back with loadCharacter retargets the same, its bones put back in the skin\'s bind pose', async () => {
    const text = spiderFbx(sk);
    expect(readFileSync(resolve(ROOT, 'tests/fixtures/character-spider.fbx'), 'utf8') === text, 'tests/fixtures/character-spider.fbx is stale: run node scripts/make-character-fixture.mjs').toBe(true);
    const bytes = new TextEncoder().encode(text).buffer;
    expect(characterFormat(bytes, 'x')).toBe('fbx');
    const root = await loadCharacter(bytes, 'fixture.fbx');
    const b = bindCharacter(root, sk, 1);
    expect(b.missing).toEqual([sk.names[sk.names.length - 1]]);
    expect(b.misfit).toBeLessThan(1e-6);
    expect(worstMiss(b, pose)).toBeLessThan(1e-4 * SIZE);
    // The file's node transforms were off the bind pose: without toBindPose the fit shows it.
    const { FBXLoader } = await import('three/examples/jsm/loaders/FBXLoader.js');
    const raw = new FBXLoader().parse(bytes, '');
    expect(bindCharacter(raw, sk, 1, 'raw').misfit).toBeGreaterThan(0.01);
  });

  it('files that are not characters are refused, naming the file', async () => {
    await expect(loadCharacter(await toGlb(staticScene()), 'box.glb')).rejects.toThrow(/box\.glb is not a character: it has no skinned mesh/);
    await expect(loadCharacter(new TextEncoder().encode('hello').buffer, 'notes.txt')).rejects.toThrow(/notes\.txt is not a character file/);
    await expect(loadCharacter(new TextEncoder().encode('not a glb at all').buffer, 'broken.glb')).rejects.toThrow(/broken\.glb is not a GLB file/);
    await expect(loadCharacter(new TextEncoder().encode('{"asset": 3').buffer, 'broken.gltf')).rejects.toThrow(/broken\.gltf could not be read as glTF/);
    await expect(loadCharacter(new TextEncoder().encode('; FBX 7.4.0 project file\nnonsense').buffer, 'broken.fbx')).rejects.toThrow(/broken\.fbx could not be read as FBX/);
  });

  it('the committed fixtures are what the fixture script writes', async () => {
    const { fixtures } = await import('../fixtures/character-fixture');
    for (const [file, make] of Object.entries(fixtures(sk))) {
      const committed = new Uint8Array(readFileSync(resolve(ROOT, 'tests/fixtures', file)));
      const fresh = new Uint8Array(await toGlb(make()));
      expect(Buffer.from(fresh).equals(Buffer.from(committed)), `tests/fixtures/${file} is stale: run node scripts/make-character-fixture.mjs`).toBe(true);
    }
  });
});

/**
 * The bundled spider's character (web/public/models/spider/character.glb, written by
 * scripts/make-spider-character.mjs from scripts/spiderCharacter.ts): the committed file passes
 * the Khronos glTF validator, its bones are the clip's joints (and End Sites) in its hierarchy at
 * the rest pose, the skin is smooth (at most two joints a vertex, weights summing to 1) and the
 * file is what the script writes today (rebuilt in memory here; stale means: run the script).
 */
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { describe, expect, it } from 'vitest';
import { parseBvh } from '../../web/src/core';
import { restPoints } from '../../web/src/export/gltfBody';
import { spiderBody, spiderCharacterGlb } from '../../scripts/spiderCharacter';
import { glbJson, validationIssues } from './glb';
import { ROOT } from './util';

const dir = resolve(ROOT, 'web/public/models/spider');
const bvh = readFileSync(resolve(dir, 'clip.bvh'), 'utf8');
const sk = parseBvh(bvh, 'clip.bvh').skeleton;
const committed = (() => { const b = readFileSync(resolve(dir, 'character.glb')); return b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength); })();
const boneNames = [...sk.names, ...sk.end_sites.map((e) => `${sk.names[e.parent]}_End`)];

describe('the bundled spider character', () => {
  it('passes the glTF validator with no errors or warnings and is small', async () => {
    expect(await validationIssues(committed)).toEqual({ errors: [], warnings: [] });
    expect(committed.byteLength).toBeLessThan(300_000);
  });

  it('is what scripts/make-spider-character.mjs writes today (else: run it and commit the file)', async () => {
    const fresh = await spiderCharacterGlb(bvh);
    expect(glbJson(committed), 'the JSON chunk (structure, names, counts, bounds)').toEqual(glbJson(fresh));
    expect(Buffer.from(committed).equals(Buffer.from(fresh)), 'the binary chunk (vertices, weights, bind matrices)').toBe(true);
  });

  it('has one skin over the clip\'s joints and End Sites, in its hierarchy, bound at the rest pose, and one material', async () => {
    const json = glbJson(committed);
    expect(json.skins).toHaveLength(1);
    expect(json.materials).toHaveLength(1);
    expect(json.animations ?? []).toHaveLength(0);
    const joints: number[] = json.skins[0].joints;
    expect(joints.map((n) => json.nodes[n].name)).toEqual(boneNames);
    sk.parents.forEach((p, j) => { if (p >= 0) expect(json.nodes[joints[p]].children).toContain(joints[j]); });
    const gltf = await new GLTFLoader().parseAsync(committed, '');
    gltf.scene.updateMatrixWorld(true);
    const { points, size } = restPoints(sk);
    const v = new THREE.Vector3();
    boneNames.forEach((name, n) => {
      const bone = gltf.scene.getObjectByName(name)!;
      expect(bone.quaternion.angleTo(new THREE.Quaternion())).toBeLessThan(1e-6);
      bone.getWorldPosition(v);
      expect(v.distanceTo(new THREE.Vector3(points[n * 3], points[n * 3 + 1], points[n * 3 + 2]))).toBeLessThan(1e-5 * size);
    });
  });

  it('is skinned smoothly: at most two joints a vertex, weights summing to 1, blends only between a joint and its parent', () => {
    const geo = spiderBody(sk), w = geo.getAttribute('skinWeight'), idx = geo.getAttribute('skinIndex');
    const J = sk.names.length;
    let blended = 0;
    for (let v = 0; v < w.count; v++) {
      expect(Math.abs(w.getX(v) + w.getY(v) + w.getZ(v) + w.getW(v) - 1)).toBeLessThan(1e-6);
      expect(w.getZ(v) + w.getW(v)).toBe(0);
      const a = idx.getX(v), b = idx.getY(v);
      expect(a).toBeLessThan(J);
      if (w.getY(v) > 0) {
        blended++;
        expect(sk.parents[a] === b || sk.parents[b] === a || sk.parents[a] === sk.parents[b], `${sk.names[a]} with ${sk.names[b]}`).toBe(true);
      }
    }
    expect(blended).toBeGreaterThan(w.count / 4);
    // Every joint of a leg moves some of the body.
    const used = new Set<number>();
    for (let v = 0; v < w.count; v++) { used.add(idx.getX(v)); if (w.getY(v) > 0) used.add(idx.getY(v)); }
    for (const name of ['Thorax', 'Abdomen', 'L1Coxa', 'L1Femur', 'L1Tibia', 'L1Tarsus', 'R4Tarsus', 'LPalp2']) expect(used).toContain(sk.names.indexOf(name));
    expect(geo.getAttribute('normal').count).toBe(w.count);
  });
});

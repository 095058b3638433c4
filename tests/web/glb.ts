/**
 * Helpers of the GLB tests: a FileReader for node (GLTFExporter reads its buffers with one; node
 * has Blob but not FileReader), the Khronos validator's errors for a GLB, its JSON chunk, and the
 * world positions of its skin's joints read back with three.js's GLTFLoader and AnimationMixer.
 */
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import validator from 'gltf-validator';

/** FileReader's readAsArrayBuffer / readAsDataURL with onloadend, on Blob.arrayBuffer(). */
class BlobReader {
  result: ArrayBuffer | string | null = null;
  onloadend: (() => void) | null = null;
  readAsArrayBuffer(blob: Blob): void {
    void blob.arrayBuffer().then((b) => { this.result = b; this.onloadend?.(); });
  }
  readAsDataURL(blob: Blob): void {
    void blob.arrayBuffer().then((b) => {
      this.result = `data:${blob.type || 'application/octet-stream'};base64,${Buffer.from(b).toString('base64')}`;
      this.onloadend?.();
    });
  }
}
if (typeof globalThis.FileReader === 'undefined') (globalThis as unknown as { FileReader: unknown }).FileReader = BlobReader;

/** "CODE at POINTER: message" for every error (severity 0) and warning (1) the validator reports; infos and hints are left out. */
export async function validationIssues(glb: ArrayBuffer): Promise<{ errors: string[]; warnings: string[] }> {
  const report = await validator.validateBytes(new Uint8Array(glb), { maxIssues: 0 });
  const say = (sev: number) => report.issues.messages.filter((m) => m.severity === sev).map((m) => `${m.code} at ${m.pointer ?? '-'}: ${m.message}`);
  return { errors: say(0), warnings: say(1) };
}

/** The GLB's JSON chunk, parsed. */
export function glbJson(glb: ArrayBuffer): any {
  const view = new DataView(glb);
  if (view.getUint32(0, true) !== 0x46546c67) throw new Error('not a GLB (magic)');
  const len = view.getUint32(12, true);
  if (view.getUint32(16, true) !== 0x4e4f534a) throw new Error('the first GLB chunk is not JSON');
  return JSON.parse(new TextDecoder().decode(new Uint8Array(glb, 20, len)));
}

/**
 * World positions (N, K, 3) of the K skin joints of the GLB's skinned mesh at times[n] seconds,
 * played by an AnimationMixer with its one animation (played once, held at the end), and of the
 * mesh's vertices listed in `vertices` (N, V, 3) as three.js skins them, with the GLB's Y-up
 * turned back to Z-up when up is 2, so they compare with FK in file axes.
 */
export async function readBackJoints(glb: ArrayBuffer, times: ArrayLike<number>, up: 1 | 2, vertices: number[] = []):
  Promise<{ positions: Float64Array; joints: number; names: string[]; skinned: Float64Array }> {
  const gltf = await new GLTFLoader().parseAsync(glb, '');
  let mesh: THREE.SkinnedMesh | null = null;
  gltf.scene.traverse((o) => { if ((o as THREE.SkinnedMesh).isSkinnedMesh) mesh = o as THREE.SkinnedMesh; });
  if (!mesh) throw new Error('the GLB has no skinned mesh');
  if (gltf.animations.length !== 1) throw new Error(`the GLB has ${gltf.animations.length} animations, expected 1`);
  const bones = (mesh as THREE.SkinnedMesh).skeleton.bones, K = bones.length;
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const action = mixer.clipAction(gltf.animations[0]);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const out = new Float64Array(times.length * K * 3), v = new THREE.Vector3(), X = new THREE.Vector3(1, 0, 0);
  const skinned = new Float64Array(times.length * vertices.length * 3), m = mesh as THREE.SkinnedMesh;
  for (let n = 0; n < times.length; n++) {
    mixer.setTime(times[n]);
    gltf.scene.updateMatrixWorld(true);
    for (let k = 0; k < K; k++) {
      bones[k].getWorldPosition(v);
      if (up === 2) v.applyAxisAngle(X, Math.PI / 2);
      out.set([v.x, v.y, v.z], (n * K + k) * 3);
    }
    m.skeleton.update();
    vertices.forEach((i, q) => {
      m.getVertexPosition(i, v).applyMatrix4(m.matrixWorld);
      if (up === 2) v.applyAxisAngle(X, Math.PI / 2);
      skinned.set([v.x, v.y, v.z], (n * vertices.length + q) * 3);
    });
  }
  return { positions: out, joints: K, names: bones.map((b) => b.name), skinned };
}

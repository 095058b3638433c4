/**
 * Reading a character file: GLB and glTF with three.js's GLTFLoader, FBX (binary or ASCII 7.x)
 * with its FBXLoader. The format is told by the file's first bytes (GLB: "glTF"; binary FBX:
 * "Kaydara FBX Binary"; glTF JSON: "{"; ASCII FBX: a "; FBX" header or "FBXHeaderExtension"), and
 * only when those say nothing by the name's extension. The root returned is named after the file
 * (errors then name it), and its skinned meshes are drawn with shadows and never culled (their
 * bounds are the bind pose's, and the motion moves them). Its bones are put in the pose their
 * skin was bound in (toBindPose), which is the bind pose retarget.ts starts from: a file's node
 * transforms may hold another (an FBX saved on an animation frame). Anything that fails is a
 * CharacterError naming the file.
 */
import * as THREE from 'three';
import { FBXLoader } from 'three/examples/jsm/loaders/FBXLoader.js';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { CharacterError, checkCharacter } from './retarget';

/** The extensions a dropped file is taken as a character for. */
export const CHARACTER_EXTENSIONS = ['.glb', '.gltf', '.fbx'];

/** Whether a file of this name is a character file by its extension. */
export function isCharacterFile(name: string): boolean {
  const n = name.toLowerCase();
  return CHARACTER_EXTENSIONS.some((e) => n.endsWith(e));
}

type Format = 'glb' | 'gltf' | 'fbx';

/** The format by the first bytes, else by the extension, else null. */
export function characterFormat(bytes: ArrayBuffer, fileName: string): Format | null {
  const head = new TextDecoder('latin1').decode(new Uint8Array(bytes, 0, Math.min(bytes.byteLength, 512)));
  if (head.startsWith('glTF')) return 'glb';
  if (head.startsWith('Kaydara FBX Binary')) return 'fbx';
  const text = head.replace(/^\ufeff|^\u00ef\u00bb\u00bf/, '').trimStart();
  if (text.startsWith('{')) return 'gltf';
  if (/^; FBX/.test(text) || text.includes('FBXHeaderExtension')) return 'fbx';
  const ext = fileName.toLowerCase().match(/\.(glb|gltf|fbx)$/);
  return ext ? (ext[1] as Format) : null;
}

/**
 * The character in `bytes` (the file `fileName`), as loaded: its scene root, bones in their bind
 * pose. `resources`: other files dropped with a .gltf (its .bin buffers and textures), by name.
 */
export async function loadCharacter(bytes: ArrayBuffer, fileName: string, resources: Map<string, Blob> = new Map()): Promise<THREE.Object3D> {
  const format = characterFormat(bytes, fileName);
  if (!format) {
    throw new CharacterError(`${fileName} is not a character file`, [
      `expected a GLB, glTF or FBX file (.glb, .gltf, .fbx); its first bytes are none of these`]);
  }
  if (format === 'glb' && !new TextDecoder('latin1').decode(new Uint8Array(bytes, 0, Math.min(4, bytes.byteLength))).startsWith('glTF')) {
    throw new CharacterError(`${fileName} is not a GLB file`, ['a GLB file starts with the four bytes "glTF"']);
  }
  const urls: string[] = [];
  const manager = new THREE.LoadingManager(() => { for (const u of urls.splice(0)) URL.revokeObjectURL(u); });
  manager.setURLModifier((url) => {
    const name = decodeURIComponent(url.split(/[\\/]/).pop() ?? url);
    const blob = resources.get(name);
    if (!blob) return url;
    const u = URL.createObjectURL(blob);
    urls.push(u);
    return u;
  });
  let root: THREE.Object3D;
  try {
    if (format === 'fbx') {
      root = new FBXLoader(manager).parse(bytes, '');
    } else {
      const data = format === 'gltf' ? new TextDecoder().decode(bytes) : bytes;
      root = (await new GLTFLoader(manager).parseAsync(data, '')).scene;
    }
  } catch (e) {
    const why = e instanceof Error ? e.message : String(e);
    throw new CharacterError(`${fileName} could not be read as ${format === 'fbx' ? 'FBX' : format === 'glb' ? 'GLB' : 'glTF'}`, [
      why.replace(/^THREE\.\w+: /, ''),
      ...(format === 'gltf' && /fetch|load|buffer/i.test(why) ? ['a .gltf with separate .bin or texture files needs them dropped with it (or use a .glb)'] : [])]);
  }
  root.name = fileName;
  checkCharacter(root, fileName);
  toBindPose(root);
  root.traverse((o) => {
    if ((o as THREE.SkinnedMesh).isSkinnedMesh) {
      o.frustumCulled = false;
      o.castShadow = true;
    }
  });
  return root;
}

/**
 * Put every bone of a skin where the skin was bound, so its mesh shows undeformed: in three.js's
 * attached bind mode a vertex is drawn at boneWorld boneInverse bindMatrix v, so the mesh is as
 * modelled when boneWorld = meshWorld bindMatrix^-1 boneInverse^-1. Parents first; a bone shared by
 * several skins takes the first's. Bones of no skin and meshes in detached mode are left as they are.
 */
export function toBindPose(root: THREE.Object3D): void {
  root.updateMatrixWorld(true);
  const want = new Map<THREE.Object3D, THREE.Matrix4>();
  root.traverse((o) => {
    const m = o as THREE.SkinnedMesh;
    if (!m.isSkinnedMesh || m.bindMode !== THREE.AttachedBindMode) return;
    const base = m.matrixWorld.clone().multiply(m.bindMatrix.clone().invert());
    m.skeleton.bones.forEach((b, i) => {
      if (b && !want.has(b)) want.set(b, base.clone().multiply(m.skeleton.boneInverses[i].clone().invert()));
    });
  });
  const local = new THREE.Matrix4();
  root.traverse((o) => {
    const w = want.get(o);
    if (!w) return;
    local.copy(o.parent ? o.parent.matrixWorld : new THREE.Matrix4()).invert().multiply(w);
    local.decompose(o.position, o.quaternion, o.scale);
    o.updateMatrixWorld(true);
  });
}

// Loaded as a module into bvhloader.html (for its import map of three).
// Reads a GLB with three.js's own GLTFLoader and plays its one animation with an AnimationMixer
// (once, held at the end), returning the world positions of its skin's joints at each time, in
// the file's axes (a Z-up export is turned back from glTF's Y-up), so the test can compare them
// with the FK the app draws. Names are the GLB's own (GLTFLoader's copies are sanitized).
import * as THREE from 'three';
import { GLTFLoader } from '/__three/examples/jsm/loaders/GLTFLoader.js';

window.threeGlbPositions = async (base64, times, up) => {
  const bytes = Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
  const gltf = await new GLTFLoader().parseAsync(bytes.buffer, '');
  let mesh = null;
  gltf.scene.traverse((o) => { if (o.isSkinnedMesh) mesh = o; });
  if (!mesh) throw new Error('the GLB has no skinned mesh');
  const json = gltf.parser.json;
  const names = json.skins[0].joints.map((n) => json.nodes[n].name);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const action = mixer.clipAction(gltf.animations[0]);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const bones = mesh.skeleton.bones, v = new THREE.Vector3(), X = new THREE.Vector3(1, 0, 0), out = [];
  for (const t of times) {
    mixer.setTime(t);
    gltf.scene.updateMatrixWorld(true);
    for (const b of bones) {
      b.getWorldPosition(v);
      if (up === 2) v.applyAxisAngle(X, Math.PI / 2);
      out.push(v.x, v.y, v.z);
    }
  }
  return { joints: bones.length, names, animations: gltf.animations.length, positions: out };
};
window.glbReady = true;

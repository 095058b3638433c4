/**
 * What the two three.js stages share: the single view's Viewer (web/src/app/viewer.ts) and the
 * crowd's renderer (web/src/crowd/renderer.ts). Each builds its own scene, lights and bones.
 */
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

/** Background (and fog) colour of both pages' scenes. */
export const BACKGROUND = 0x20242c;

/** A 1 x 1 horizontal plane that only shows shadows; the stage scales and places it. */
export function shadowGround(): THREE.Mesh {
  const ground = new THREE.Mesh(new THREE.PlaneGeometry(1, 1), new THREE.ShadowMaterial({ opacity: 0.35 }));
  ground.rotation.x = -Math.PI / 2;
  ground.receiveShadow = true;
  return ground;
}

/** Damped orbit controls for `camera`, and the canvas and camera aspect kept at the container's size. */
export function orbitInContainer(renderer: THREE.WebGLRenderer, camera: THREE.PerspectiveCamera, container: HTMLElement): OrbitControls {
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = true;
  const resize = (): void => {
    const w = Math.max(1, container.clientWidth), h = Math.max(1, container.clientHeight);
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  };
  new ResizeObserver(resize).observe(container);
  resize();
  return controls;
}

/**
 * What the two three.js stages share: the single view's Viewer (./viewer.ts) and the
 * crowd's renderer (./crowdRenderer.ts). Each builds its own scene, lights and bones.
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

/** Camera presets: the direction the camera looks from (three.js world, Y up), unnormalized. */
export const VIEWS = {
  perspective: [0.45, 0.35, 1],
  front: [0, 0.08, 1],
  side: [1, 0.08, 0],
  top: [0, 1, 0.0001],
} as const;
export type ViewName = keyof typeof VIEWS;

/**
 * Aim `camera` at a sphere (centre, radius; three.js world) from the preset direction `view`,
 * near enough that the whole sphere fits the view, and make `controls` orbit its centre.
 */
export function frameSphere(camera: THREE.PerspectiveCamera, controls: OrbitControls, centre: THREE.Vector3, radius: number, view: ViewName): void {
  const [x, y, z] = VIEWS[view];
  const dir = new THREE.Vector3(x, y, z).normalize();
  const fov = THREE.MathUtils.degToRad(camera.fov);
  const half = Math.min(fov, 2 * Math.atan(Math.tan(fov / 2) * camera.aspect)) / 2;
  const dist = Math.max(radius, 1e-6) / Math.sin(half) * 1.05;
  controls.target.copy(centre);
  camera.position.copy(centre).addScaledVector(dir, dist);
  camera.far = Math.max(camera.far, dist * 4);
  camera.updateProjectionMatrix();
  controls.update();
}

/** Fit a directional light's shadow camera to a square of half-width `half` around its target. */
export function fitShadow(light: THREE.DirectionalLight, half: number, near: number, far: number): void {
  const cam = light.shadow.camera;
  cam.left = cam.bottom = -half;
  cam.right = cam.top = half;
  cam.near = near;
  cam.far = far;
  cam.updateProjectionMatrix();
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

/**
 * The crowd's bodies: every shown agent drawn as its own copy of the model's character (three's
 * SkeletonUtils.clone of the loaded character, its skin bound to its own bones), posed each
 * frame by view/retarget.ts from the agent's motion and placed where the agent is.
 *
 * Posing reuses the crowd's own per-frame posing (view/poser.ts): after Poser.pose(agent, t)
 * has taken the two frames f0, f1 around the playback time (FK into its buffers) and their
 * ground transforms, the body is posed with poseCharacter at the fractional frame f0 + w (joint
 * world rotations slerped, the root's FK position blended linearly, as the poser blends it) and
 * placed by frame f0's ground transform. Where the poser blends across the end of a motion (a
 * loop's last frame into the next cycle's frame 0, each with its own transform), the body shows
 * the nearer of the two frames. The copy's root gets the matrix ground o fileFromRoot (the
 * binding's stand on the skeleton in file coordinates), under this class's group, which sits in
 * the crowd renderer's group (file units; a Z-up skeleton turned to three's Y-up there). Nothing
 * is allocated per frame: the copies, their bindings' scratch and their materials are made when
 * an agent is first shown in a slot, and kept for the next crowd.
 *
 * The group's world matrices are updated here while posing (matrixWorldAutoUpdate off), so the
 * posing cost counts every bone's matrix; the skinning itself (bone matrices times the inverse
 * bind matrices, and the vertex shader) happens in renderer.render().
 */
import * as THREE from 'three';
import { clone as cloneSkinned } from 'three/examples/jsm/utils/SkeletonUtils.js';
import { groundIndices } from '../core/index';
import type { Skeleton } from '../core/index';
import { loadCharacter } from './character';
import type { Poser, PosedAgent } from './poser';
import { bindCharacter, bindClone, poseCharacter, type CharacterBinding } from './retarget';

/** How far each body's colours go from the character's own towards its agent's colour (0: not at all, 1: all the way). */
const TINT = 0.6;

interface Body {
  root: THREE.Object3D;
  binding: CharacterBinding;
  /** The copy's own materials with a colour, and their colours in the character file. */
  materials: (THREE.Material & { color: THREE.Color; emissive?: THREE.Color })[];
  base: THREE.Color[];
  meshes: THREE.SkinnedMesh[];
}

export class CrowdBodies {
  /** Holds the bodies; add it where the crowd's points are (file coordinates). */
  readonly group = new THREE.Group();
  private bodies: (Body | null)[];
  private ia: number;
  private ib: number;
  private up: number;
  private place = new THREE.Matrix4();
  private castShadow = false;

  /** `binding`: the loaded character bound to the skeleton (never posed itself); `capacity`: agent slots; `upAxis`: the skeleton's (1: Y, 2: Z). */
  constructor(readonly binding: CharacterBinding, readonly capacity: number, upAxis: 1 | 2) {
    this.bodies = new Array(capacity).fill(null);
    [this.ia, this.ib] = groundIndices(upAxis);
    this.up = upAxis;
    this.group.matrixWorldAutoUpdate = false;
    this.group.name = 'crowd bodies';
  }

  /** The character's name (its file) for messages. */
  get name(): string {
    return this.binding.root.name;
  }

  /** Show agent i's body (made on first use) or hide it (null). */
  setAgent(i: number, agent: PosedAgent | null): void {
    if (!agent) {
      if (this.bodies[i]) this.bodies[i]!.root.visible = false;
      return;
    }
    const body = this.bodies[i] ?? (this.bodies[i] = this.make());
    body.root.visible = true;
  }

  /** How many bodies are shown. */
  shown(): number {
    return this.bodies.reduce((n, b) => n + (b?.root.visible ? 1 : 0), 0);
  }

  /** Hide every body. */
  clear(): void {
    for (const b of this.bodies) if (b) b.root.visible = false;
  }

  /** Colour agent i's body: the character's colours moved towards `color` (TINT), lit up when selected. */
  paint(i: number, color: THREE.Color, selected: boolean): void {
    const b = this.bodies[i];
    if (!b) return;
    b.materials.forEach((m, k) => {
      m.color.copy(b.base[k]).lerp(color, TINT);
      m.emissive?.setScalar(selected ? 0.35 : 0);
    });
  }

  set shadows(on: boolean) {
    this.castShadow = on;
    for (const b of this.bodies) if (b) for (const m of b.meshes) m.castShadow = on;
  }

  /** Before posing a frame: bring the group's own world matrix up to date (its children are posed one by one). */
  beginFrame(): void {
    this.group.updateWorldMatrix(true, false);
  }

  /**
   * Pose agent i's body as `poser` just posed `agent` (call right after poser.pose for the same
   * agent; see the file comment) and update its world matrices. Allocates nothing.
   */
  pose(i: number, agent: PosedAgent, poser: Poser): void {
    const b = this.bodies[i];
    if (!b) return;
    const { f0, f1, w } = poser.last;
    let frame = f0 + w, g = poser.tA;
    if (w > 0 && f1 !== f0 + 1) {
      frame = w < 0.5 ? f0 : f1;
      g = w < 0.5 ? poser.tA : poser.tB;
    }
    poseCharacter(b.binding, agent.pose, frame);
    // Ground transform (cos, sin, ta, tb) as a matrix (column-major): a' = c a - s b + ta, b' = s a + c b + tb.
    const e = this.place.elements, ia = this.ia, ib = this.ib, iu = this.up;
    e.fill(0);
    e[15] = 1;
    e[iu * 4 + iu] = 1;
    e[ia * 4 + ia] = g[0]; e[ia * 4 + ib] = g[1];
    e[ib * 4 + ia] = -g[1]; e[ib * 4 + ib] = g[0];
    e[12 + ia] = g[2]; e[12 + ib] = g[3];
    b.root.matrix.multiplyMatrices(this.place, b.binding.fileFromRoot);
    b.root.updateMatrixWorld(true);
  }

  /** The body of slot i (null before an agent was first shown there), for tests. */
  bodyOf(i: number): THREE.Object3D | null {
    return this.bodies[i]?.root ?? null;
  }

  /** Free the copies' materials and bone textures (the geometry is the character's, shared). */
  dispose(): void {
    for (const b of this.bodies) {
      if (!b) continue;
      for (const m of b.materials) m.dispose();
      for (const m of b.meshes) m.skeleton.dispose();
    }
    this.bodies.fill(null);
    this.group.clear();
  }

  private make(): Body {
    const root = cloneSkinned(this.binding.root);
    const binding = bindClone(this.binding, root);
    root.matrixAutoUpdate = false;
    const materials: Body['materials'] = [], base: THREE.Color[] = [], meshes: THREE.SkinnedMesh[] = [];
    root.traverse((o) => {
      const mesh = o as THREE.SkinnedMesh;
      if (!mesh.isMesh) return;
      if (mesh.isSkinnedMesh) meshes.push(mesh);
      mesh.castShadow = this.castShadow;
      const own = (Array.isArray(mesh.material) ? mesh.material : [mesh.material]).map((m) => {
        const c = m.clone();
        if ((c as Body['materials'][number]).color?.isColor) {
          materials.push(c as Body['materials'][number]);
          base.push((c as Body['materials'][number]).color.clone());
        }
        return c;
      });
      mesh.material = Array.isArray(mesh.material) ? own : own[0];
    });
    this.group.add(root);
    return { root, binding, materials, base, meshes };
  }
}

/**
 * The crowd bodies of a model's character file (`bytes` of the file `name`: GLB, glTF or FBX),
 * bound to `sk`; throws view/retarget.ts's CharacterError naming the file when it is not a
 * character or none of its bones matches a joint. `binding.missing` lists the joints it lacks.
 */
export async function loadCrowdBodies(character: { bytes: ArrayBuffer; name: string }, sk: Skeleton, upAxis: 1 | 2, capacity: number): Promise<CrowdBodies> {
  const root = await loadCharacter(character.bytes, character.name);
  return new CrowdBodies(bindCharacter(root, sk, upAxis, character.name), capacity, upAxis);
}

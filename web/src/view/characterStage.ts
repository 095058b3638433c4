/**
 * A bound character on the viewer's stage: one copy (SkeletonUtils.clone, sharing geometry and
 * materials) per shown motion, each stood on the skeleton (retarget.ts standOnSkeleton) at that
 * motion's place in the row (Viewer.shiftOf, in the viewer's file-coordinate overlay, so a Z-up
 * clip's turn applies), and posed at the frame the viewer draws that motion at.
 */
import * as THREE from 'three';
import { clone as cloneSkinned } from 'three/examples/jsm/utils/SkeletonUtils.js';
import type { LocalPose } from '../core/index';
import { bindClone, poseCharacter, standOnSkeleton, type CharacterBinding } from './retarget';
import type { Viewer } from './viewer';

interface Copy {
  binding: CharacterBinding;
  holder: THREE.Group;
}

export class CharacterStage {
  /** Whether the copies are drawn. */
  show = true;
  private group = new THREE.Group();
  private copies: Copy[] = [];
  private source: CharacterBinding | null = null;

  constructor(private viewer: Viewer) {
    this.group.name = 'characters';
    viewer.overlay.add(this.group);
  }

  /** The character to show: its binding on the loaded root, which is never posed itself; null: none. */
  set(b: CharacterBinding | null): void {
    this.source = b;
    this.layout();
  }

  get binding(): CharacterBinding | null {
    return this.source;
  }

  /** One copy per motion the viewer shows now, at its place (call after Viewer.setActors). */
  layout(): void {
    for (const c of this.copies) {
      this.group.remove(c.holder);
      c.holder.traverse((o) => (o as THREE.SkinnedMesh).isSkinnedMesh && (o as THREE.SkinnedMesh).skeleton.dispose());
    }
    this.copies = [];
    const src = this.source;
    if (!src) return;
    for (let i = 0; i < this.viewer.count; i++) {
      const binding = bindClone(src, cloneSkinned(src.root));
      standOnSkeleton(binding);
      const holder = new THREE.Group();
      holder.position.copy(this.viewer.shiftOf(i));
      holder.add(binding.root);
      this.group.add(holder);
      this.copies.push({ binding, holder });
    }
  }

  /** Pose copy i on poses[i] (the shown motions' (F, J) local transforms; null: not drawn) at time t seconds. */
  pose(poses: (LocalPose | null)[], t: number): void {
    this.copies.forEach((c, i) => {
      const p = poses[i];
      c.holder.visible = this.show && !!p && this.viewer.isVisible(i);
      if (c.holder.visible) poseCharacter(c.binding, p!, this.viewer.frameAt(i, t));
    });
  }

  /** Whether each copy was drawn at the last pose(): shown, with its motion visible. */
  drawn(): boolean[] {
    return this.copies.map((c) => c.holder.visible);
  }

  /** Per joint, the three.js world position of its bone on copy i posed on `pose` at frame f (null: no bone). */
  bonePositions(i: number, pose: LocalPose, f: number): (number[] | null)[] {
    const c = this.copies[i];
    if (!c) throw new Error(`no character copy ${i} (${this.copies.length} shown)`);
    poseCharacter(c.binding, pose, f);
    c.holder.updateWorldMatrix(true, true);
    return c.binding.bones.map((b) => (b ? b.getWorldPosition(new THREE.Vector3()).toArray() : null));
  }
}

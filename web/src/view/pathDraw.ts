/**
 * Ground paths on the stage: the path a Path edit asks for, drawn on the ground as a line in file
 * coordinates (the viewer's overlay group, so a Z-up clip's turn applies), once while the user
 * draws it and then once beside every motion that walks it (moved by that motion's layout shift).
 * Points are ground coordinates (a, b) along side and forward0 (shared/FEATURES.md).
 */
import * as THREE from 'three';
import { groundAxes } from '../core/index';
import type { Rig } from './rig';
import type { Viewer } from './viewer';

const PATH_COLOR = 0xffe14d;

/** File coordinates -> ground (a, b). */
export function toGround(p: THREE.Vector3, up: 1 | 2): [number, number] {
  const { side, forward } = groundAxes(up);
  const v = [p.x, p.y, p.z];
  return [v[0] * side[0] + v[1] * side[1] + v[2] * side[2], v[0] * forward[0] + v[1] * forward[1] + v[2] * forward[2]];
}

export class PathOverlay {
  private lines: THREE.Line[] = [];

  constructor(private viewer: Viewer, private rig: () => Rig | null) {}

  /** Remove every drawn path. */
  clear(): void {
    for (const l of this.lines) {
      this.viewer.overlay.remove(l);
      l.geometry.dispose();
      (l.material as THREE.Material).dispose();
    }
    this.lines = [];
  }

  /** Draw `points` (a, b) once per offset (file units; none: once where they are). */
  show(points: number[][], offsets: THREE.Vector3[] = [new THREE.Vector3()]): void {
    this.clear();
    const rig = this.rig();
    if (!rig || points.length < 1) return;
    const { side, forward } = groundAxes(rig.upAxis);
    const lift = rig.size * 0.004; // just above the ground, under the feet
    for (const off of offsets) {
      const verts = points.flatMap(([a, b]) => {
        const v = [0, 1, 2].map((k) => a * side[k] + b * forward[k] + (k === rig.upAxis ? rig.groundHeight + lift : 0));
        return [v[0] + off.x, v[1] + off.y, v[2] + off.z];
      });
      if (points.length === 1) verts.push(...verts.map((v, k) => v + (k === 0 ? rig.size * 0.02 : 0)));
      const geo = new THREE.BufferGeometry().setAttribute('position', new THREE.Float32BufferAttribute(verts, 3));
      const line = new THREE.Line(geo, new THREE.LineBasicMaterial({ color: PATH_COLOR }));
      this.viewer.overlay.add(line);
      this.lines.push(line);
    }
  }
}

/**
 * Picking joints on the stage: a click (a press and release that barely moved, so an orbit drag
 * is not a click) on the canvas finds the joint drawn nearest to the pointer among the visible
 * motions, within a few pixels. The stage's points are joints then End Sites; an End Site picks
 * its joint. subtreePoints() gives the points to highlight for a set of picked joints.
 */
import type { Rig } from './rig';
import type { Viewer } from './viewer';

/** Farthest a click may land from a joint on screen, pixels. */
const PICK_PX = 14;
/** A press and release further apart than this is a drag (orbit), not a click. */
const CLICK_PX = 5;

/** Call `onClick(ndcX, ndcY)` for clicks (not drags) on the viewer's canvas while `active()` holds. */
export function onStageClick(viewer: Viewer, active: () => boolean, onClick: (ndcX: number, ndcY: number) => void): void {
  const canvas = viewer.canvas;
  let down: [number, number] | null = null;
  canvas.addEventListener('pointerdown', (ev) => { down = [ev.clientX, ev.clientY]; });
  canvas.addEventListener('pointerup', (ev) => {
    const from = down;
    down = null;
    if (!from || !active() || Math.hypot(ev.clientX - from[0], ev.clientY - from[1]) > CLICK_PX) return;
    const r = canvas.getBoundingClientRect();
    onClick(((ev.clientX - r.left) / r.width) * 2 - 1, -(((ev.clientY - r.top) / r.height) * 2 - 1));
  });
}

/** The joint drawn nearest to (ndcX, ndcY) at time t on a visible motion, or null when none is within PICK_PX. */
export function pickJoint(viewer: Viewer, rig: Rig, t: number, ndcX: number, ndcY: number): number | null {
  const r = viewer.canvas.getBoundingClientRect();
  let best: number | null = null, bestPx = PICK_PX;
  for (let i = 0; i < viewer.count; i++) {
    if (!viewer.isVisible(i)) continue;
    const ndc = viewer.screenPointsAt(i, t);
    for (let k = 0; k < rig.points; k++) {
      if (ndc[3 * k + 2] > 1) continue; // behind the far plane
      const px = Math.hypot(((ndc[3 * k] - ndcX) * r.width) / 2, ((ndc[3 * k + 1] - ndcY) * r.height) / 2);
      if (px < bestPx) {
        bestPx = px;
        best = k < rig.joints ? k : rig.endSites[k - rig.joints].parent;
      }
    }
  }
  return best;
}

/** The points (joints then End Sites) in the subtrees of the given joints. */
export function subtreePoints(rig: Rig, joints: Iterable<number>): number[] {
  const inside = new Array<boolean>(rig.joints).fill(false);
  for (const j of joints) inside[j] = true;
  for (let j = 0; j < rig.joints; j++) if (rig.parents[j] >= 0 && inside[rig.parents[j]]) inside[j] = true;
  const out: number[] = [];
  inside.forEach((on, j) => { if (on) out.push(j); });
  rig.endSites.forEach((e, k) => { if (inside[e.parent]) out.push(rig.joints + k); });
  return out;
}

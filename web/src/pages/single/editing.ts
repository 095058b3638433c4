/**
 * The Edit panel's side on the stage of the single view: joints picked on the skeleton for a
 * Body parts edit, a path drawn on the ground, and what the shown edit fixed (its ranges on the
 * timeline, its joints highlighted, its path beside every variation that walks it); and the
 * motions an edit can keep pieces of. The request itself is read by ./edit.ts.
 */
import { features_with_rotations } from '../../core/index';
import { onStageClick, pickJoint, subtreePoints } from '../../view/jointPick';
import { PathOverlay, toGround } from '../../view/pathDraw';
import type { Playback } from '../../view/playback';
import { showFixedRanges } from '../../view/timelineMarks';
import { $ } from '../../view/ui';
import type { Viewer } from '../../view/viewer';
import { showEditFields, type EditRequest, type EditSource } from './edit';
import type { Loaded, Variation } from './motions';

/** What the editing reads from the page, when asked. */
export interface EditingHost {
  viewer: Viewer;
  playback: Playback;
  model(): Loaded | null;
  variations(): Variation[];
  /** The edit the shown variations come from (null: plain variations). */
  lastEdit(): EditRequest | null;
  /** How many motions are shown: the clip (when shown), then the variations. */
  shown(): number;
}

export class Editing {
  /** Joints picked on the skeleton for a Body parts edit. */
  picked: number[] = [];
  /** Ground points of the path being drawn, (a, b) each; drawing: clicks on the ground add points. */
  drawn: number[][] = [];
  drawing = false;
  private paths: PathOverlay;

  constructor(private host: EditingHost) {
    this.paths = new PathOverlay(host.viewer, () => host.model()?.rig ?? null);
  }

  /** A new model: nothing picked, nothing drawn, not drawing. */
  reset(): void {
    this.picked = [];
    this.drawn = [];
    this.setDrawing(false);
  }

  /** The motions an edit can keep pieces of: the training clip (its clip.f32) and every variation. */
  sources(): EditSource[] {
    const m = this.host.model();
    if (!m) return [];
    const clip = m.clipFeatures ? [{ label: 'training clip', features: m.clipFeatures, frames: m.manifest.training.clip_frames }] : [];
    // A variation as shown (locked or not): its features with the rotations foot locking changed.
    return [...clip, ...this.host.variations().map((v) => ({ label: v.actor.label, features: features_with_rotations(m.manifest, v.features, v.raw, v.pose), frames: v.pose.frames }))];
  }

  /** Drawing a path: clicks on the ground add points; the Draw button says Finish meanwhile. */
  setDrawing(on: boolean): void {
    this.drawing = on;
    $('path-draw').textContent = on ? 'Finish' : 'Draw';
    $('viewport').classList.toggle('drawing', on);
    if (on) this.drawn = [];
    this.showPathInfo();
  }

  private showPathInfo(): void {
    const n = this.drawn.length;
    $('path-info').textContent = this.drawing ? `Click points on the ground (${n} so far), then Finish.` : n ? `Drawn path: ${n} points.` : '';
  }

  /** What the edit fixed, shown: its ranges on the timeline, its joints highlighted (and the joints
   *  being picked), its path on the ground beside every variation that walks it. */
  showFixed(): void {
    const model = this.host.model(), variations = this.host.variations(), { viewer, playback } = this.host;
    if (!model) return;
    const e = this.host.lastEdit(), parts = $<HTMLSelectElement>('edit-kind').value === 'parts';
    showFixedRanges(e && variations.length ? e.ranges : [], playback.duration);
    viewer.setHighlight(subtreePoints(model.rig, [...(e && variations.length ? e.joints : []), ...(parts ? this.picked : [])]));
    const names = this.picked.map((j) => model.manifest.skeleton.names[j]);
    $('parts-picked').textContent = names.length ? `Picked: ${names.join(', ')} (and below).` : 'Click joints on the skeleton to pick them (again: drop them).';
    const drawnNow = this.drawing || ($<HTMLSelectElement>('edit-kind').value === 'path' && $<HTMLSelectElement>('path-shape').value === 'drawn');
    if (drawnNow && (this.drawing || !e?.path)) this.paths.show(this.drawn);
    else if (e?.path && variations.length) {
      const first = this.host.shown() - variations.length;
      this.paths.show(e.path, variations.map((_, i) => viewer.shiftOf(first + i)));
    } else this.paths.clear();
    playback.invalidate();
  }

  private pick(ndcX: number, ndcY: number): void {
    const model = this.host.model();
    if (!model) return;
    const j = pickJoint(this.host.viewer, model.rig, this.host.playback.time, ndcX, ndcY);
    if (j === null) return;
    this.picked = this.picked.includes(j) ? this.picked.filter((k) => k !== j) : [...this.picked, j];
    this.showFixed();
  }

  private addPathPoint(ndcX: number, ndcY: number): void {
    const model = this.host.model(), p = this.host.viewer.groundAt(ndcX, ndcY);
    if (!model || !p) return;
    this.drawn.push(toGround(p, model.manifest.features.up_axis));
    this.showPathInfo();
    this.showFixed();
  }

  /** The Edit panel's kind and shape selects, Clear and Draw buttons, and clicks on the stage. */
  bindControls(): void {
    for (const id of ['edit-kind', 'parts-mode', 'path-shape']) {
      $(id).addEventListener('change', () => {
        showEditFields();
        if (this.drawing && $<HTMLSelectElement>('edit-kind').value !== 'path') this.setDrawing(false);
        this.showFixed();
      });
    }
    $('path-keys').addEventListener('input', () => showEditFields());
    showEditFields();
    $('parts-clear').addEventListener('click', () => { this.picked = []; this.showFixed(); });
    $('path-draw').addEventListener('click', () => {
      this.setDrawing(!this.drawing);
      if (this.drawing) $<HTMLSelectElement>('path-shape').value = 'drawn';
      showEditFields();
      this.showFixed();
    });
    $('path-clear').addEventListener('click', () => { this.drawn = []; this.setDrawing(false); this.showFixed(); });
    onStageClick(this.host.viewer, () => this.drawing, (x, y) => this.addPathPoint(x, y));
    onStageClick(this.host.viewer, () => !this.drawing && $<HTMLSelectElement>('edit-kind').value === 'parts', (x, y) => this.pick(x, y));
  }
}

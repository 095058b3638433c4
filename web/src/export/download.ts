/**
 * BVH download of one variation: the training clip's exact hierarchy and frame time, continuous
 * Euler angles (core writeBvh), and a file name that says model, seed and length.
 */
import { writeBvh } from '../core/index';
import type { LocalPose, Manifest } from '../core/index';

/** "spider_seed7_10.0s.bvh"; variation b > 0 of a batch adds "_v{b}" (b counts from 0). */
export function bvhFileName(model: string, seed: number, seconds: number, variation: number): string {
  const safe = model.replace(/[^A-Za-z0-9_-]+/g, '_') || 'model';
  return `${safe}_seed${seed}${variation > 0 ? `_v${variation}` : ''}_${seconds.toFixed(1)}s.bvh`;
}

export function bvhText(m: Manifest, pose: LocalPose): string {
  return writeBvh(m.skeleton, pose, m.frame_time);
}

/** Let the browser save `text` as `name`. */
export function saveText(text: string, name: string): void {
  saveBytes(text, name, 'text/plain');
}

/** Let the browser save `data` as `name`. */
export function saveBytes(data: BlobPart, name: string, type: string): void {
  const url = URL.createObjectURL(new Blob([data], { type }));
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

/**
 * BVH download of one variation: the training clip's exact hierarchy, continuous Euler angles
 * (core writeBvh), the export options applied (frame rate, in place; core exportOptions.ts), and
 * a file name that says model, seed, length and the options.
 */
import { applyExportOptions, DEFAULT_EXPORT, exportTag, writeBvh } from '../core/index';
import type { ExportOptions, LocalPose, Manifest } from '../core/index';

/** "spider_seed7_10.0s.bvh"; variation b > 0 of a batch adds "_v{b}" (b counts from 0). */
export function bvhFileName(model: string, seed: number, seconds: number, variation: number): string {
  const safe = model.replace(/[^A-Za-z0-9_-]+/g, '_') || 'model';
  return `${safe}_seed${seed}${variation > 0 ? `_v${variation}` : ''}_${seconds.toFixed(1)}s.bvh`;
}

/** "name_30fps_inplace.ext" from "name.ext": the options' tag before the extension (nothing for the defaults). */
export function taggedName(name: string, opts: ExportOptions): string {
  const tag = exportTag(opts);
  return tag ? name.replace(/(\.[A-Za-z0-9]+)?$/, (ext) => `_${tag}${ext}`) : name;
}

/** A motion of the model (at m.frame_time) as exported with `opts`, and its seconds per frame. */
export function exportedPose(m: Manifest, pose: LocalPose, opts: ExportOptions): { pose: LocalPose; frameTime: number } {
  return applyExportOptions(pose, m.frame_time, { upAxis: m.features.up_axis, headingAxis: m.features.heading_axis }, opts);
}

export function bvhText(m: Manifest, pose: LocalPose, opts: ExportOptions = DEFAULT_EXPORT): string {
  const out = exportedPose(m, pose, opts);
  return writeBvh(m.skeleton, out.pose, out.frameTime);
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

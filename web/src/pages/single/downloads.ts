/**
 * The single view's downloads: a variation's file name (the edit's kind and the export options'
 * tag in it), its BVH text, its BVH or GLB file, and every variation as BVH in one zip. A failure
 * goes to the page's error panel through the host's `fail`.
 */
import type { Manifest } from '../../core/index';
import { bvhFileName, bvhText, saveBytes, saveText, taggedName } from '../../export/download';
import { glbFileName, motionGlb } from '../../export/gltf';
import { zipFiles } from '../../export/zip';
import { exportOptions } from '../../view/exportControls';
import type { EditKind } from './edit';
import type { Variation } from './motions';

/** What the downloads read from the page, when asked. */
export interface DownloadsHost {
  manifest(): Manifest | null;
  variations(): Variation[];
  /** The kind of the edit the variations come from; undefined for plain variations. */
  editKind(): EditKind | undefined;
  fail(headline: string, e: unknown): void;
}

export class Downloads {
  constructor(private host: DownloadsHost) {}

  /** Variation i's BVH file name, with the export options' tag. */
  variationName(i: number): string {
    const v = this.host.variations()[i], m = this.host.manifest()!, kind = this.host.editKind();
    const name = bvhFileName(m.name, v.seed, v.seconds, v.index);
    return taggedName(kind ? name.replace(/\.bvh$/, `_${kind}.bvh`) : name, exportOptions()); // an edit says which
  }

  variationBvh(i: number): { name: string; text: string } {
    return { name: this.variationName(i), text: bvhText(this.host.manifest()!, this.host.variations()[i].pose, exportOptions()) };
  }

  /** Variation i as a BVH file. */
  downloadBvh(i: number): void {
    try {
      const { name, text } = this.variationBvh(i);
      saveText(text, name);
    } catch (e) {
      this.host.fail('Could not write the BVH file', e);
    }
  }

  /** Variation i as GLB (export/gltf.ts), with the export options. */
  async downloadGlb(i: number): Promise<void> {
    const v = this.host.variations()[i], m = this.host.manifest();
    if (!v || !m) return;
    try {
      const name = glbFileName(this.variationName(i));
      saveBytes(await motionGlb(m, v.pose, name.replace(/\.glb$/, ''), exportOptions()), name, 'model/gltf-binary');
    } catch (e) {
      this.host.fail('Could not write the GLB file', e);
    }
  }

  /** Every variation as BVH in one zip. */
  downloadAll(): void {
    const m = this.host.manifest(), variations = this.host.variations();
    if (!m || !variations.length) return;
    try {
      const enc = new TextEncoder();
      const files = variations.map((_, i) => {
        const { name, text } = this.variationBvh(i);
        return { name, data: enc.encode(text) };
      });
      const v = variations[0];
      const safe = m.name.replace(/[^A-Za-z0-9_-]+/g, '_') || 'model';
      saveBytes(zipFiles(files) as BlobPart, `${safe}_seed${v.seed}_${files.length}_variations_${v.seconds.toFixed(1)}s.zip`, 'application/zip');
    } catch (e) {
      this.host.fail('Could not write the zip of variations', e);
    }
  }
}

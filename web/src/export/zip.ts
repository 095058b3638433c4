/**
 * A ZIP archive of named files, DEFLATE-compressed by fflate (BVH text shrinks to about a fifth).
 * Names are "/"-separated relative paths, UTF-8; each must be unique, since an archive with two
 * entries of one name unpacks differently from tool to tool.
 */
import { zipSync, type Zippable } from 'fflate';

export interface ZipEntry {
  /** Path inside the archive, "/" separated, UTF-8. */
  name: string;
  data: Uint8Array;
}

/** The archive of `entries`, in their order, each stamped with `date` (default: now). */
export function zipFiles(entries: ZipEntry[], date: Date = new Date()): Uint8Array {
  const files: Zippable = {};
  for (const e of entries) {
    if (e.name === '' || e.name.startsWith('/') || /(^|\/)\.\.(\/|$)/.test(e.name)) {
      throw new Error(`zip: "${e.name}" is not a relative path inside the archive`);
    }
    if (Object.prototype.hasOwnProperty.call(files, e.name)) throw new Error(`zip: two entries are named "${e.name}"`);
    files[e.name] = [e.data, {}];
  }
  return zipSync(files, { level: 6, mtime: date });
}

/**
 * A minimal ZIP archive writer and reader (PKWARE APPNOTE 6.3): "stored" entries only (method 0,
 * no compression), CRC-32 per entry, UTF-8 names, no ZIP64 (so below 4 GiB and 65535 entries,
 * which a crowd of 500 BVH files never reaches). The crowd export writes one; the tests and
 * anyone curious read it back with readZip() or Python's zipfile.
 *
 * Layout: for each entry a local file header (30 bytes + name) and its bytes, then the central
 * directory (46 bytes + name per entry) and the end-of-central-directory record (22 bytes).
 * Little-endian throughout.
 */

export interface ZipEntry {
  /** Path inside the archive, "/" separated, UTF-8. */
  name: string;
  data: Uint8Array;
}

const LOCAL = 0x04034b50, CENTRAL = 0x02014b50, END = 0x06054b50;
const UTF8_FLAG = 0x0800; // general purpose bit 11: the name is UTF-8
const VERSION = 20; // 2.0: the minimum for a plain stored file

let crcTable: Uint32Array | null = null;

/** CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320) of `data`, as an unsigned 32-bit number. */
export function crc32(data: Uint8Array, crc = 0): number {
  if (!crcTable) {
    crcTable = new Uint32Array(256);
    for (let n = 0; n < 256; n++) {
      let c = n;
      for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
      crcTable[n] = c >>> 0;
    }
  }
  let c = ~crc >>> 0;
  for (let i = 0; i < data.length; i++) c = crcTable[(c ^ data[i]) & 0xff] ^ (c >>> 8);
  return ~c >>> 0;
}

/** MS-DOS time and date words of a Date (local time, 2-second resolution, years 1980..2107). */
function dosTime(d: Date): { time: number; date: number } {
  const year = Math.min(2107, Math.max(1980, d.getFullYear()));
  return {
    time: (d.getHours() << 11) | (d.getMinutes() << 5) | (d.getSeconds() >> 1),
    date: ((year - 1980) << 9) | ((d.getMonth() + 1) << 5) | d.getDate(),
  };
}

/** The archive's bytes: `entries` in order, each stored uncompressed. `date` stamps every entry. */
export function writeZip(entries: ZipEntry[], date: Date = new Date()): Uint8Array {
  if (entries.length > 0xffff) throw new Error(`zip: ${entries.length} entries, this writer supports at most 65535`);
  const enc = new TextEncoder();
  const names = entries.map((e) => enc.encode(e.name));
  const seen = new Set<string>();
  for (const e of entries) {
    if (!e.name || e.name.startsWith('/') || e.name.includes('\\')) throw new Error(`zip: entry name ${JSON.stringify(e.name)} must be a relative path with "/" separators`);
    if (seen.has(e.name)) throw new Error(`zip: two entries are named ${JSON.stringify(e.name)}`);
    seen.add(e.name);
  }
  let localSize = 0, centralSize = 0;
  entries.forEach((e, i) => {
    localSize += 30 + names[i].length + e.data.length;
    centralSize += 46 + names[i].length;
  });
  if (localSize + centralSize + 22 > 0xffffffff) throw new Error('zip: the archive would exceed 4 GiB, which needs ZIP64');
  const out = new Uint8Array(localSize + centralSize + 22);
  const v = new DataView(out.buffer);
  const { time, date: day } = dosTime(date);
  const offsets: number[] = [], crcs: number[] = [];
  let p = 0;
  entries.forEach((e, i) => {
    const crc = crc32(e.data);
    offsets.push(p);
    crcs.push(crc);
    v.setUint32(p, LOCAL, true);
    v.setUint16(p + 4, VERSION, true);
    v.setUint16(p + 6, UTF8_FLAG, true);
    v.setUint16(p + 8, 0, true); // method: stored
    v.setUint16(p + 10, time, true);
    v.setUint16(p + 12, day, true);
    v.setUint32(p + 14, crc, true);
    v.setUint32(p + 18, e.data.length, true); // compressed size
    v.setUint32(p + 22, e.data.length, true); // uncompressed size
    v.setUint16(p + 26, names[i].length, true);
    v.setUint16(p + 28, 0, true); // extra field length
    out.set(names[i], p + 30);
    out.set(e.data, p + 30 + names[i].length);
    p += 30 + names[i].length + e.data.length;
  });
  const centralStart = p;
  entries.forEach((e, i) => {
    v.setUint32(p, CENTRAL, true);
    v.setUint16(p + 4, VERSION, true); // version made by (MS-DOS attributes)
    v.setUint16(p + 6, VERSION, true); // version needed
    v.setUint16(p + 8, UTF8_FLAG, true);
    v.setUint16(p + 10, 0, true);
    v.setUint16(p + 12, time, true);
    v.setUint16(p + 14, day, true);
    v.setUint32(p + 16, crcs[i], true);
    v.setUint32(p + 20, e.data.length, true);
    v.setUint32(p + 24, e.data.length, true);
    v.setUint16(p + 28, names[i].length, true);
    // extra length, comment length, disk number, internal attributes: 0
    v.setUint32(p + 38, 0, true); // external attributes
    v.setUint32(p + 42, offsets[i], true);
    out.set(names[i], p + 46);
    p += 46 + names[i].length;
  });
  v.setUint32(p, END, true);
  v.setUint16(p + 8, entries.length, true); // entries on this disk
  v.setUint16(p + 10, entries.length, true); // entries in all
  v.setUint32(p + 12, p - centralStart, true);
  v.setUint32(p + 16, centralStart, true);
  return out;
}

/**
 * The entries of a stored-only archive, read through its central directory; checks every
 * signature, size and CRC-32 and throws an Error that names the entry and what is wrong.
 */
export function readZip(bytes: Uint8Array): ZipEntry[] {
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const dec = new TextDecoder('utf-8', { fatal: true });
  let end = -1;
  for (let p = bytes.length - 22; p >= Math.max(0, bytes.length - 22 - 0xffff); p--) {
    if (v.getUint32(p, true) === END) { end = p; break; }
  }
  if (end < 0) throw new Error('zip: no end-of-central-directory record (not a zip file, or truncated)');
  const count = v.getUint16(end + 10, true), cdStart = v.getUint32(end + 16, true);
  const out: ZipEntry[] = [];
  let p = cdStart;
  for (let i = 0; i < count; i++) {
    if (p + 46 > bytes.length || v.getUint32(p, true) !== CENTRAL) throw new Error(`zip: central directory entry ${i} is missing or damaged`);
    const method = v.getUint16(p + 10, true), crc = v.getUint32(p + 16, true);
    const size = v.getUint32(p + 20, true), usize = v.getUint32(p + 24, true);
    const nlen = v.getUint16(p + 28, true), xlen = v.getUint16(p + 30, true), clen = v.getUint16(p + 32, true);
    const local = v.getUint32(p + 42, true);
    const name = dec.decode(bytes.subarray(p + 46, p + 46 + nlen));
    if (method !== 0) throw new Error(`zip: ${name} uses compression method ${method}; this reader handles only stored (0)`);
    if (size !== usize) throw new Error(`zip: ${name} is stored but its sizes differ (${size} vs ${usize})`);
    if (v.getUint32(local, true) !== LOCAL) throw new Error(`zip: ${name}: no local header at offset ${local}`);
    const dataStart = local + 30 + v.getUint16(local + 26, true) + v.getUint16(local + 28, true);
    if (dataStart + size > bytes.length) throw new Error(`zip: ${name}: its ${size} bytes run past the end of the file`);
    const data = bytes.slice(dataStart, dataStart + size);
    const got = crc32(data);
    if (got !== crc) throw new Error(`zip: ${name}: CRC-32 is ${got.toString(16)}, the directory says ${crc.toString(16)}`);
    out.push({ name, data });
    p += 46 + nlen + xlen + clen;
  }
  return out;
}

import { describe, expect, it } from 'vitest';
import { crc32, readZip, writeZip } from '../../web/src/crowd/zip';

const enc = new TextEncoder();

describe('crowd zip writer', () => {
  it('CRC-32 matches the standard check values', () => {
    expect(crc32(enc.encode('123456789'))).toBe(0xcbf43926);
    expect(crc32(new Uint8Array(0))).toBe(0);
    expect(crc32(enc.encode('The quick brown fox jumps over the lazy dog'))).toBe(0x414fa339);
  });

  it('round-trips names (UTF-8, folders) and bytes through readZip', () => {
    const big = new Uint8Array(70000).map((_, i) => (i * 31 + 7) & 0xff);
    const entries = [
      { name: 'placements.json', data: enc.encode('{"a": 1}\n') },
      { name: 'crowd/agent_000.bvh', data: enc.encode('HIERARCHY\n') },
      { name: 'empty.txt', data: new Uint8Array(0) },
      { name: 'ünïcode-名前.bvh', data: big },
    ];
    const bytes = writeZip(entries, new Date(2026, 0, 2, 3, 4, 6));
    const back = readZip(bytes);
    expect(back.map((e) => e.name)).toEqual(entries.map((e) => e.name));
    back.forEach((e, i) => expect(Array.from(e.data)).toEqual(Array.from(entries[i].data)));
    // Stored: the archive is the data plus 76 bytes + 2 names per entry + 22.
    const names = entries.reduce((s, e) => s + enc.encode(e.name).length, 0);
    expect(bytes.length).toBe(entries.reduce((s, e) => s + e.data.length, 0) + 76 * entries.length + 2 * names + 22);
    // The DOS date of the first local header: 2026-01-02 03:04:06.
    const v = new DataView(bytes.buffer);
    expect(v.getUint16(10, true)).toBe((3 << 11) | (4 << 5) | 3);
    expect(v.getUint16(12, true)).toBe(((2026 - 1980) << 9) | (1 << 5) | 2);
  });

  it('readZip finds a damaged byte through the CRC and names the entry', () => {
    const bytes = writeZip([{ name: 'a.bvh', data: enc.encode('MOTION\nFrames: 1\n') }]);
    bytes[30 + 5 + 3] ^= 0x20; // inside the data of a.bvh
    expect(() => readZip(bytes)).toThrow(/a\.bvh: CRC-32/);
    expect(() => readZip(new Uint8Array(10))).toThrow(/end-of-central-directory/);
  });

  it('refuses duplicate and absolute names', () => {
    const d = new Uint8Array(1);
    expect(() => writeZip([{ name: 'x', data: d }, { name: 'x', data: d }])).toThrow(/two entries are named "x"/);
    expect(() => writeZip([{ name: '/etc/x', data: d }])).toThrow(/relative path/);
  });
});

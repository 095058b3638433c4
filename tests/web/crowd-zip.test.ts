import { unzipSync } from 'fflate';
import { describe, expect, it } from 'vitest';
import { zipFiles } from '../../web/src/export/zip';

const enc = new TextEncoder();

describe('crowd zip (fflate)', () => {
  it('round-trips names (UTF-8, folders) and bytes', () => {
    const big = new Uint8Array(70000).map((_, i) => (i * 31 + 7) & 0xff);
    const entries = [
      { name: 'placements.json', data: enc.encode('{"a": 1}\n') },
      { name: 'crowd/agent_000.bvh', data: enc.encode('HIERARCHY\n') },
      { name: 'empty.txt', data: new Uint8Array(0) },
      { name: 'ünïcode-名前.bvh', data: big },
    ];
    const back = unzipSync(zipFiles(entries, new Date(2026, 0, 2, 3, 4, 6)));
    expect(Object.keys(back)).toEqual(entries.map((e) => e.name));
    for (const e of entries) expect(Array.from(back[e.name])).toEqual(Array.from(e.data));
  });

  it('compresses: BVH-like text takes far less than stored', () => {
    const lines = Array.from({ length: 2000 }, (_, f) => Array.from({ length: 60 }, (_, c) => (Math.sin(f * 0.05 + c) * 90).toFixed(6)).join(' '));
    const text = enc.encode(`HIERARCHY\nMOTION\nFrames: 2000\n${lines.join('\n')}\n`);
    const bytes = zipFiles([{ name: 'a.bvh', data: text }]);
    expect(bytes.length).toBeLessThan(text.length * 0.6);
  });

  it('stamps the date and refuses duplicate and absolute names', () => {
    const bytes = zipFiles([{ name: 'a', data: new Uint8Array(1) }], new Date(2026, 0, 2, 3, 4, 6));
    const v = new DataView(bytes.buffer, bytes.byteOffset);
    expect(v.getUint32(0, true)).toBe(0x04034b50);
    expect(v.getUint16(12, true)).toBe(((2026 - 1980) << 9) | (1 << 5) | 2);
    const d = new Uint8Array(1);
    expect(() => zipFiles([{ name: 'x', data: d }, { name: 'x', data: d }])).toThrow(/two entries are named "x"/);
    expect(() => zipFiles([{ name: '/etc/x', data: d }])).toThrow(/relative path/);
    expect(() => zipFiles([{ name: 'a/../../x', data: d }])).toThrow(/relative path/);
  });
});

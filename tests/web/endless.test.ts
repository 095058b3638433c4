import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { parseManifest } from '../../web/src/core';
import { CHUNK_SECONDS, CONTEXT_SECONDS, appendChunk, chunkFrames, chunkRequest } from '../../web/src/pages/single/endless';
import { VECTORS } from './util';

const m = parseManifest(JSON.parse(readFileSync(resolve(VECTORS, 'tiny', 'manifest.json'), 'utf8')), 'tiny/manifest.json');
const C = m.features.num_channels;

describe('endless playback chunks', () => {
  it('fix each motion\'s last second at the chunk\'s start, and append only the frames after it', () => {
    const L = 50, { K, N } = chunkFrames(m, L);
    expect(K).toBe(Math.round(CONTEXT_SECONDS / m.frame_time));
    expect(N).toBe(Math.round(CHUNK_SECONDS / m.frame_time));
    const a = Float32Array.from({ length: C * L }, (_, i) => i), b = Float32Array.from({ length: C * L }, (_, i) => -i);
    const req = chunkRequest(m, [a, b], L), F = K + N;
    expect(req.mask.length).toBe(2 * C * F);
    for (const [q, z] of [[0, a], [1, b]] as const) {
      for (let c = 0; c < C; c++) {
        for (let i = 0; i < F; i++) {
          const at = q * C * F + c * F + i;
          expect(req.mask[at]).toBe(i < K ? 1 : 0);
          expect(req.x_known[at]).toBe(i < K ? z[c * L + L - K + i] : 0);
        }
      }
    }
    // a chunk that kept its context exactly joins with no repeated or missing frame
    const chunk = new Float32Array(C * F);
    for (let c = 0; c < C; c++) for (let i = 0; i < F; i++) chunk[c * F + i] = i < K ? a[c * L + L - K + i] : 1000 + i;
    const grown = appendChunk(C, a, L, chunk, K);
    expect(grown.length).toBe(C * (L + N));
    for (let c = 0; c < C; c++) {
      for (let i = 0; i < L + N; i++) expect(grown[c * (L + N) + i]).toBe(i < L ? a[c * L + i] : 1000 + K + i - L);
    }
  });

  it('a motion shorter than a second gives all of itself as the context', () => {
    expect(chunkFrames(m, 10).K).toBe(10);
  });
});

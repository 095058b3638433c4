import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import { clipOffset, clipWindow, closenessStep, makeDiffusion, ortNet, parseManifest, sample, sampleSeed, varietyStep } from '../../web/src/core';
import { expectClose, flat, goldenSuite, VECTORS } from './util';

describe('variety and closeness', () => {
  it('closeness is 1 - variety; variety 1 is pure noise', () => {
    expect(varietyStep(1, 1000)).toBeUndefined();
    expect(closenessStep(0, 1000)).toBeUndefined();
    expect(varietyStep(0, 1000)).toBe(10);
    expect(closenessStep(1, 1000)).toBe(10);
    expect(closenessStep(0.5, 1000)).toBe(varietyStep(0.5, 1000));
    expect(() => varietyStep(1.5, 1000)).toThrow(/variety is 1.5/);
  });
});

goldenSuite('sdedit.json', (doc) => {
  it('start steps and clip offsets match Python', () => {
    for (const [T, want] of Object.entries(doc.variety_step as Record<string, (number | null)[]>)) {
      expect(doc.varieties.map((v: number) => varietyStep(v, Number(T)) ?? null)).toEqual(want);
    }
    for (const [s, F, off] of doc.clip_offset) expect(clipOffset(s, F)).toBe(off);
    const w = doc.wrap, C = w.clip.length, F = w.clip[0].length;
    expectClose(clipWindow(Float32Array.from(flat(w.clip)), C, F, w.frames, w.offset), flat(w.window), 1e-6, 'wrapped window');
  });

  it('a variety run of the tiny model matches Python within 1e-4', async () => {
    const m = parseManifest(JSON.parse(readFileSync(resolve(VECTORS, 'tiny', 'manifest.json'), 'utf8')), 'tiny/manifest.json');
    ort.env.wasm.numThreads = 1;
    const session = await ort.InferenceSession.create(readFileSync(resolve(VECTORS, 'tiny', 'model.onnx')));
    const run = doc.run, C = run.channels, L = run.frames, B = run.batch;
    const clip = Float32Array.from(flat(run.clip)), clipFrames = clip.length / C;
    const x0 = new Float32Array(B * C * L);
    for (let b = 0; b < B; b++) {
      const off = clipOffset(sampleSeed(run.seed, b), clipFrames);
      expect(off).toBe(run.offsets[b]);
      clipWindow(clip, C, clipFrames, L, off, x0, b * C * L);
    }
    const z = await sample(ortNet(ort, session, m), makeDiffusion(m.diffusion), C, {
      batch: B, frames: L, steps: run.ddim_steps, mode: 'ddim', seed: run.seed, startStep: varietyStep(run.variety, m.diffusion.timesteps), startX0: x0,
    });
    expect(varietyStep(run.variety, m.diffusion.timesteps)).toBe(run.t0);
    expectClose(z, flat(run.final), 1e-4, 'final x0');
  });
});

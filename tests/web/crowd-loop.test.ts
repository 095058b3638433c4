/**
 * Seamless loops: loopNet's circular padding, exact circular behaviour with a real exported
 * network, the cycle transform that carries root travel, and the seam of generated loops
 * against the training clip's own frame-to-frame changes.
 *
 * The model: HERD_MODEL (a model folder) when set, else the bundled default
 * web/public/models/spider/, else shared/vectors/tiny/ (no clip there: the seam is then compared
 * with the generated motion's own frame-to-frame changes).
 */
import { existsSync, readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import { decode, denormalize, fk, makeDiffusion, ortNet, parseManifest, sample, type LocalPose, type Manifest, type Net } from '../../web/src/core';
import { cyclePower, decodeLoop, loopNet, loopPad } from '../../web/src/core';
import { Poser } from '../../web/src/view/poser';
import { ROOT } from './util';

const relative_ = (p: string) => (p.startsWith(ROOT + '/') ? p.slice(ROOT.length + 1) : p);

ort.env.wasm.numThreads = 1;

const candidates = [process.env.HERD_MODEL, resolve(ROOT, 'web/public/models/spider'), resolve(ROOT, 'shared/vectors/tiny')]
  .filter((d): d is string => !!d && existsSync(resolve(d, 'manifest.json')));
const MODEL_DIR = candidates[0] ?? null;

async function openModel(dir: string): Promise<{ m: Manifest; net: Net; clip: Float32Array | null }> {
  const m = parseManifest(JSON.parse(readFileSync(resolve(dir, 'manifest.json'), 'utf8')), dir);
  const session = await ort.InferenceSession.create(readFileSync(resolve(dir, m.model.file)), { executionProviders: ['wasm'] });
  const f32 = m.clip ? resolve(dir, m.clip.features) : null;
  const clip = f32 && existsSync(f32) ? new Float32Array(new Uint8Array(readFileSync(f32)).buffer) : null;
  return { m, net: ortNet(ort, session, m), clip };
}

/** Positions relative to the root (F, J, 3) of world points (F, P, 3), joints only. */
function relative(points: Float64Array, F: number, P: number, J: number): Float64Array {
  const out = new Float64Array(F * J * 3);
  for (let f = 0; f < F; f++) {
    for (let j = 0; j < J; j++) for (let k = 0; k < 3; k++) out[(f * J + j) * 3 + k] = points[(f * P + j) * 3 + k] - points[f * P * 3 + k];
  }
  return out;
}

/** Mean over joints of |rel[g][j] - rel[f][j]|, file units. */
function change(rel: Float64Array, J: number, f: number, g: number): number {
  let s = 0;
  for (let j = 0; j < J; j++) {
    const a = (f * J + j) * 3, b = (g * J + j) * 3;
    s += Math.hypot(rel[b] - rel[a], rel[b + 1] - rel[a + 1], rel[b + 2] - rel[a + 2]);
  }
  return s / J;
}

function percentile(v: number[], q: number): number {
  const s = [...v].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(q * (s.length - 1) + 0.5))];
}

function roll(x: Float32Array, B: number, C: number, L: number, shift: number): Float32Array {
  const out = new Float32Array(x.length);
  for (let r = 0; r < B * C; r++) for (let i = 0; i < L; i++) out[r * L + ((i + shift) % L)] = x[r * L + i];
  return out;
}

describe('loopNet: circular padding', () => {
  it('pads each row with the frames from the other end and crops the output back', async () => {
    const seen: Float32Array[] = [];
    const echo: Net = async (x, _t, B, C, L) => { seen.push(x.slice()); return x.map((v, i) => v + (i % L)); };
    const x = Float32Array.from({ length: 2 * 3 * 4 }, (_, i) => i); // B=2, C=3, L=4
    const y = await loopNet(echo, 3)(x, new Float32Array(2), 2, 3, 4);
    expect(Array.from(seen[0].subarray(0, 10))).toEqual([1, 2, 3, 0, 1, 2, 3, 0, 1, 2]);
    expect(Array.from(seen[0].subarray(50, 60))).toEqual([21, 22, 23, 20, 21, 22, 23, 20, 21, 22]);
    // The middle of each padded row comes back: x + its padded frame index (pad .. pad + L - 1).
    expect(Array.from(y.subarray(0, 4))).toEqual([3, 5, 7, 9]);
  });

  it('wraps more than once when the pad is longer than the motion', async () => {
    let got: number[] = [];
    const spy: Net = async (x) => { got = Array.from(x); return x; };
    await loopNet(spy, 5)(Float32Array.from([10, 11]), new Float32Array(1), 1, 1, 2);
    expect(got).toEqual([11, 10, 11, 10, 11, 10, 11, 10, 11, 10, 11, 10]);
  });
});

describe('cycle transform', () => {
  it('G^k is k repetitions of G', () => {
    const c = { yaw: 0.4, da: 3, db: -1 };
    const m = new Float64Array(4);
    let p = [0.5, 2];
    for (let k = 1; k <= 5; k++) {
      const cs = Math.cos(c.yaw), sn = Math.sin(c.yaw);
      p = [cs * p[0] - sn * p[1] + c.da, sn * p[0] + cs * p[1] + c.db];
      cyclePower(c, k, m);
      const q = [m[0] * 0.5 - m[1] * 2 + m[2], m[1] * 0.5 + m[0] * 2 + m[3]];
      expect(q[0]).toBeCloseTo(p[0], 10);
      expect(q[1]).toBeCloseTo(p[1], 10);
    }
    cyclePower({ yaw: 0, da: 2, db: 1 }, 3, m);
    expect(Array.from(m)).toEqual([1, 0, 6, 3]);
  });
});

describe('crowd playback (Poser)', () => {
  // One joint walking +Z (forward for Y-up) 1 unit a frame, 5 frames, at ground height 2.
  const L = 5, ft = 0.1;
  const pose = { frames: L, joints: 1, trans: new Float64Array(L * 3), rots: new Float64Array(L * 9) };
  for (let f = 0; f < L; f++) { pose.trans.set([0, 2, f], f * 3); pose.rots.set([1, 0, 0, 0, 1, 0, 0, 0, 1], f * 9); }
  const placement = { a: 10, b: 20, heading: Math.PI / 2 }; // (a, b) = (Z, X); a quarter turn sends +Z to +X
  const at = (poser: Poser, agent: Parameters<Poser['pose']>[0], t: number) => { const o = new Float64Array(3); poser.pose(agent, t, o); return Array.from(o, (v) => Math.round(v * 1e9) / 1e9 + 0); };

  it('places, blends between frames, and starts a motion that does not loop over at its placement', () => {
    const poser = new Poser([-1], [], 1, ft);
    const agent = { pose, cycle: null, placement, t0: 1 };
    expect(at(poser, agent, 0.5)).toEqual([20, 2, 10]); // before its clock starts: frame 0
    expect(at(poser, agent, 1 + 1.5 * ft)).toEqual([21.5, 2, 10]); // halfway between frames 1 and 2
    expect(at(poser, agent, 1 + (L - 1) * ft + 0.5 * ft)).toEqual([20.5, 2, 10]); // played through: from the start again
  });

  it('a loop flows from its last frame into the next cycle moved by G, or in place without carry', () => {
    const poser = new Poser([-1], [], 1, ft);
    const agent = { pose, cycle: { yaw: 0, da: 5, db: 0 }, placement, t0: 0 };
    expect(at(poser, agent, (L - 0.5) * ft)).toEqual([24.5, 2, 10]); // halfway from frame 4 (x 24) to the next frame 0 (x 25)
    expect(at(poser, agent, (2 * L + 1) * ft)).toEqual([31, 2, 10]); // cycle 2, frame 1: 10 further on
    poser.carry = false;
    expect(at(poser, agent, (2 * L + 1) * ft)).toEqual([21, 2, 10]);
  });
});

describe.runIf(MODEL_DIR)(`seamless loops with a real model (${MODEL_DIR && relative_(MODEL_DIR)})`, () => {
  it('the wrapped network is exactly circular: shifting the input in time shifts the output', async () => {
    const { m, net } = await openModel(MODEL_DIR!);
    const C = m.features.num_channels, B = 1, L = Math.max(48, m.model.min_frames * 2), shift = 17;
    const x = Float32Array.from({ length: B * C * L }, (_, i) => Math.sin(i * 0.37) + 0.3 * Math.cos(i * 1.91));
    const t = new Float32Array([400]);
    const looped = loopNet(net, loopPad(m));
    const a = roll((await looped(x, t, B, C, L)).slice(), B, C, L, shift);
    const b = (await looped(roll(x, B, C, L, shift), t, B, C, L)).slice();
    let worst = 0, plain = 0;
    for (let i = 0; i < a.length; i++) worst = Math.max(worst, Math.abs(a[i] - b[i]));
    const pa = roll(await net(x, t, B, C, L), B, C, L, shift), pb = await net(roll(x, B, C, L, shift), t, B, C, L);
    for (let i = 0; i < pa.length; i++) plain = Math.max(plain, Math.abs(pa[i] - pb[i]));
    expect(worst).toBeLessThan(1e-4);
    expect(plain).toBeGreaterThan(1e-2); // the unwrapped net sees the ends: not circular
  });

  it('decodeLoop gives the very pose decode gives (the one worker serves both pages\' loops)', () => {
    const m = parseManifest(JSON.parse(readFileSync(resolve(MODEL_DIR!, 'manifest.json'), 'utf8')), MODEL_DIR!);
    const C = m.features.num_channels, L = 9;
    const x = denormalize(m, Float32Array.from({ length: C * L }, (_, i) => Math.sin(i * 0.37)), 1, L);
    const plain = decode(m, x, L), { pose } = decodeLoop(m, x, L);
    expect(Array.from(pose.trans)).toEqual(Array.from(plain.trans));
    expect(Array.from(pose.rots)).toEqual(Array.from(plain.rots));
  });

  it('root travel: cycle k of a looped motion is its first cycle moved by G^k, as the crowd plays it', async () => {
    const m = parseManifest(JSON.parse(readFileSync(resolve(MODEL_DIR!, 'manifest.json'), 'utf8')), MODEL_DIR!);
    const C = m.features.num_channels, L = 12, J = m.skeleton.names.length, ft = m.frame_time;
    const z = Float32Array.from({ length: C * L }, (_, i) => 0.8 * Math.sin(i * 0.71) + 0.4 * Math.cos(i * 0.13));
    const x = denormalize(m, z, 1, L);
    // The same features three times over, decoded in one go: what walking on through two loop points means.
    const x3 = new Float64Array(C * 3 * L);
    for (let c = 0; c < C; c++) for (let i = 0; i < 3 * L; i++) x3[c * 3 * L + i] = x[c * L + (i % L)];
    const long = fk(m.skeleton.parents, decode(m, x3, 3 * L)).pos;
    const { pose, cycle } = decodeLoop(m, x, L);
    const poser = new Poser(m.skeleton.parents, m.skeleton.end_sites, m.features.up_axis, ft, true);
    const pts = new Float64Array(poser.points * 3);
    const scale = Math.max(1, ...Array.from(long, Math.abs));
    for (let f = 0; f < 3 * L - 1; f++) {
      poser.pose({ pose, cycle, placement: { a: 0, b: 0, heading: 0 }, t0: 0 }, f * ft, pts);
      let worst = 0;
      for (let k = 0; k < J * 3; k++) worst = Math.max(worst, Math.abs(pts[k] - long[f * J * 3 + k]));
      expect(worst / scale).toBeLessThan(1e-9);
    }
    // Without carry the second cycle plays in place: frame L is frame 0 again.
    poser.carry = false;
    poser.pose({ pose, cycle, placement: { a: 0, b: 0, heading: 0 }, t0: 0 }, L * ft, pts);
    for (let k = 0; k < J * 3; k++) expect(pts[k]).toBeCloseTo(long[k], 9);
  });

  it('the pose change across the loop point is within the clip\'s 95th-percentile frame-to-frame change (median of 4 loops)', async () => {
    const { m, net, clip } = await openModel(MODEL_DIR!);
    const C = m.features.num_channels, J = m.skeleton.names.length, ft = m.frame_time;
    const B = 4, L = Math.max(m.model.min_frames, Math.round(4 / ft)), steps = 20;
    const diff = makeDiffusion(m.diffusion);
    const opts = { batch: B, frames: L, steps, mode: 'ddim' as const, seed: 11 };
    const zLoop = await sample(loopNet(net, loopPad(m)), diff, C, opts);
    const zPlain = await sample(net, diff, C, opts);
    const xLoop = denormalize(m, zLoop, B, L), xPlain = denormalize(m, zPlain, B, L);
    const poser = new Poser(m.skeleton.parents, m.skeleton.end_sites, m.features.up_axis, ft, true);
    const P = poser.points;

    // The reference: per-frame changes of the training clip (or, without one, of the generated loops' interiors).
    let ref: number[] = [];
    if (clip) {
      const F = m.training.clip_frames;
      const pose = decode(m, denormalize(m, clip, 1, F), F);
      const rel = relative(worldPoints(pose, m), F, J, J);
      for (let f = 0; f + 1 < F; f++) ref.push(change(rel, J, f, f + 1));
    }
    const seams: number[] = [], plainSeams: number[] = [], interior: number[] = [], ownMax: number[] = [];
    for (let b = 0; b < B; b++) {
      const { pose, cycle } = decodeLoop(m, xLoop.subarray(b * C * L, (b + 1) * C * L), L);
      // Frames 0 .. L of the looped agent as the crowd plays them (frame L = the next cycle's frame 0).
      const agent = { pose, cycle, placement: { a: 0, b: 0, heading: 0 }, t0: 0 };
      const pts = new Float64Array((L + 1) * P * 3);
      for (let f = 0; f <= L; f++) poser.pose(agent, f * ft, pts, f * P * 3);
      const rel = relative(pts, L + 1, P, J);
      seams.push(change(rel, J, L - 1, L));
      const own: number[] = [];
      for (let f = 0; f + 1 < L; f++) own.push(change(rel, J, f, f + 1));
      ownMax.push(Math.max(...own));
      interior.push(...own);
      const plain = decode(m, xPlain.subarray(b * C * L, (b + 1) * C * L), L);
      const prel = relative(worldPoints(plain, m), L, J, J);
      plainSeams.push(change(prel, J, L - 1, 0));
    }
    if (!clip) ref = interior;
    const p95 = percentile(ref, 0.95);
    console.log(`loop seams ${seams.map((s) => s.toFixed(4)).join(', ')}; without loopNet ${plainSeams.map((s) => s.toFixed(4)).join(', ')}; ` +
      `${clip ? 'clip' : 'interior'} frame-to-frame p95 ${p95.toFixed(4)}, median ${percentile(ref, 0.5).toFixed(4)}; ` +
      `each loop's own largest step ${ownMax.map((s) => s.toFixed(4)).join(', ')} (file units, mean over joints)`);
    // The loop point is a frame like any other, so it may fall on a fast phase of the motion: the
    // typical (median) seam is within the clip's 95th percentile, and no seam is larger than the
    // largest step inside its own motion. Without loopNet both fail by an order of magnitude.
    expect(percentile(seams, 0.5)).toBeLessThanOrEqual(p95);
    seams.forEach((s, b) => expect(s).toBeLessThanOrEqual(ownMax[b]));
  });
});

/** FK joint positions (F, J, 3) of a pose. */
function worldPoints(pose: LocalPose, m: Manifest): Float64Array {
  return fk(m.skeleton.parents, pose).pos;
}

describe.runIf(!MODEL_DIR)('seamless loops with a real model', () => {
  it('needs a model', () => {
    throw new Error('no model: web/public/models/spider/ and shared/vectors/tiny/ are both missing (or set HERD_MODEL)');
  });
});

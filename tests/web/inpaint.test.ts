import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import {
  WALKS, circle_points, clean_points, clip_travel, combine_parts, context_guide, decode, denormalize, inpaint_x0, joint_channels, keep_guide, keep_mask, line_points, loopNet,
  clipOffset, clipWindow, fillNoise, makeDiffusion, meeting_joints, merge, ortNet, parseManifest, path_length, path_note, path_root, q_sample, walk_share,
  own_guide, restore_fixed_rotations, sample, sampleSeed, start_clean, start_mask, tile_known, varietyStep, features_with_rotations,
  type Known, type LocalPose, type Net, type SamplerMode,
} from '../../web/src/core';
import { blend_joins, ease, join_width, restore_and_blend, row_offsets } from '../../web/src/core/joins';
import { smoothTime } from '../../web/src/core/smoothing';
import { expectClose, flat, goldenSuite, VECTORS } from './util';

const m = parseManifest(JSON.parse(readFileSync(resolve(VECTORS, 'tiny', 'manifest.json'), 'utf8')), 'tiny/manifest.json');
const C = m.features.num_channels, ft = m.frame_time;
const diff = makeDiffusion(m.diffusion);

/** A stand-in network, nonlinear and mixing neighbouring frames (so fixed values reach the generated ones). */
const blur: Net = async (x, t, B, C2, L) => {
  const out = new Float32Array(x.length), a = Math.sqrt(diff.alphas_cumprod[t[0]]);
  for (let r = 0; r < B * C2; r++) {
    for (let i = 0; i < L; i++) {
      const l = x[r * L + Math.max(0, i - 1)], c = x[r * L + i], h = x[r * L + Math.min(L - 1, i + 1)];
      out[r * L + i] = Math.tanh(a * (0.25 * l + 0.5 * c + 0.25 * h));
    }
  }
  return out;
};

/** Counting wrapper. */
function counted(net: Net): { net: Net; calls: () => number } {
  let n = 0;
  return { net: async (x, t, B, C2, L) => { n++; return net(x, t, B, C2, L); }, calls: () => n };
}

/** A seeded source motion (C, S) of normalized values. */
function source(S: number, k = 1): Float32Array {
  return Float32Array.from({ length: C * S }, (_, i) => Math.sin(0.37 * i * k + k));
}

function fixedValues(z: Float32Array, known: Known): { fixed: number; differ: number } {
  let fixed = 0, differ = 0;
  for (let i = 0; i < z.length; i++) {
    if (known.mask[i] > 0.5) { fixed++; if (z[i] !== known.x_known[i]) differ++; }
  }
  return { fixed, differ };
}

describe('masks of a request (keep_mask, joint_channels, combine_parts)', () => {
  it('a piece copies source frames round(start / ft) .. round(end / ft) to output frames from round(out / ft)', () => {
    const src = source(40), L = 30;
    // 0.5 s = 15 frames at 30 fps; 0.25 s = 7.5 frames rounds up to 8 (halves up)
    const k = keep_mask(m, src, [{ src_start: 0.25, src_end: 0.5, out_start: 0.1 }], L);
    for (let c = 0; c < C; c++) {
      for (let i = 0; i < L; i++) {
        const inside = i >= 3 && i <= 3 + 15 - 8;
        expect(k.mask[c * L + i]).toBe(inside ? 1 : 0);
        expect(k.x_known[c * L + i]).toBe(inside ? src[c * 40 + 8 + i - 3] : 0);
      }
    }
    const key = keep_mask(m, src, [{ src_start: 1, src_end: 1, out_start: 0 }], L); // a keyframe: one frame
    expect(key.mask.reduce((s, v) => s + v, 0)).toBe(C);
  });

  it('refuses a piece outside the source, an output too short for it, overlapping pieces and no piece', () => {
    const src = source(40);
    expect(() => keep_mask(m, src, [{ src_start: 1, src_end: 1.4, out_start: 0 }], 30)).toThrow(/piece 1 .*source frames 30 to 42, the source has frames 0 to 39/);
    expect(() => keep_mask(m, src, [{ src_start: 0.5, src_end: 0.2, out_start: 0 }], 30)).toThrow(/must not end before it starts/);
    expect(() => keep_mask(m, src, [{ src_start: 0, src_end: 0.5, out_start: 0.6 }], 30)).toThrow(/output frames 18 to 33, the output has frames 0 to 29.*too short/);
    expect(() => keep_mask(m, src, [{ src_start: 0, src_end: 0.3, out_start: 0 }, { src_start: 0, src_end: 0.1, out_start: 0.2 }], 30))
      .toThrow(/piece 2 .* overlaps piece 1 in the output \(frames 6 to 9\)/);
    expect(() => keep_mask(m, src, [], 30)).toThrow(/no piece/);
  });

  it('joint_channels: a joint fixes its subtree; the root slices only when the root is named', () => {
    const on = (names: string[]) => m.features.slices.filter((s) => joint_channels(m, names)[s.offset] === 1).map((s) => s.name);
    expect(on(['Neck:1'])).toEqual(['rotation:Neck:1', 'rotation:Head', 'position:Neck:1']);
    expect(on(['Tail', 'Head'])).toEqual(['rotation:Head', 'rotation:Tail']);
    expect(on(['Root'])).toEqual(m.features.slices.map((s) => s.name));
    expect(() => joint_channels(m, ['Wing'])).toThrow(/joint "Wing" is not in the skeleton \(its joints: Root, Spine/);
    // a keep restricted to the channels fixes only those
    const k = keep_mask(m, source(10), [{ src_start: 0, src_end: 9 * ft, out_start: 0 }], 10, joint_channels(m, ['Tail']));
    for (let c = 0; c < C; c++) expect(k.mask[c * 10]).toBe(c >= 28 && c < 34 ? 1 : 0);
  });

  it('combine_parts: A on the picked channels, B elsewhere, the meeting joints\' pose channels free', () => {
    const L = 6, a = source(L, 1), b = source(L, 2);
    expect(meeting_joints(m, ['Head'])).toEqual([2, 3]); // Head and its parent Neck:1
    expect(meeting_joints(m, ['Neck:1', 'Head'])).toEqual([1, 2]); // Head lies inside Neck:1's subtree
    const k = combine_parts(m, a, b, ['Neck:1']);
    const free = new Set(m.features.slices.filter((s) => ['rotation:Spine', 'rotation:Neck:1', 'position:Neck:1'].includes(s.name))
      .flatMap((s) => Array.from({ length: s.size }, (_, q) => s.offset + q)));
    const picked = joint_channels(m, ['Neck:1']);
    for (let c = 0; c < C; c++) {
      for (let i = 0; i < L; i++) {
        expect(k.mask[c * L + i]).toBe(free.has(c) ? 0 : 1);
        expect(k.x_known[c * L + i]).toBe((picked[c] ? a : b)[c * L + i]);
      }
    }
    expect(() => combine_parts(m, a, source(L + 1), ['Head'])).toThrow(/two motions of one length: they have 6 and 7 frames/);
  });

  it('merge lets the second request win where both fix a value; tile_known repeats a request per motion', () => {
    const one: Known = { x_known: Float32Array.from([1, 2, 3]), mask: Float32Array.from([1, 1, 0]) };
    const two: Known = { x_known: Float32Array.from([9, 8, 7]), mask: Float32Array.from([0, 1, 1]) };
    const both = merge(one, two);
    expect(Array.from(both.x_known)).toEqual([1, 8, 7]);
    expect(Array.from(both.mask)).toEqual([1, 1, 1]);
    const t = tile_known(one, 2);
    expect(Array.from(t.x_known)).toEqual([1, 2, 3, 1, 2, 3]);
    expect(() => inpaint_x0(new Float32Array(2), one)).toThrow(/x0 has 2 values, x_known 3/);
  });

  it('an SDEdit start takes the fixed values, then the guide, then the clip; merge and tile_known keep the guide', () => {
    const clip = Float32Array.from([10, 20, 30, 40]);
    const k: Known = { x_known: Float32Array.from([1, 2, 3, 4]), mask: Float32Array.from([1, 0, 0, 0]),
      x_guide: Float32Array.from([5, 6, 7, 8]), guide: Float32Array.from([1, 1, 0, 0]) };
    expect(Array.from(start_clean(clip, k))).toEqual([1, 6, 30, 40]);
    expect(Array.from(start_clean(clip, { x_known: k.x_known, mask: k.mask }))).toEqual([1, 20, 30, 40]);
    const path: Known = { x_known: Float32Array.from([0, 0, 0, 9]), mask: Float32Array.from([0, 0, 0, 1]) };
    const both = merge(k, path);
    expect(Array.from(start_clean(clip, both))).toEqual([1, 6, 30, 9]);
    expect(Array.from(tile_known(both, 2).guide!)).toEqual([1, 1, 0, 0, 1, 1, 0, 0]);
    expect(() => start_clean(clip, { ...k, guide: undefined })).toThrow(/come together/);
    const own = own_guide({ x_known: k.x_known, mask: k.mask });
    expect(Array.from(own.guide!)).toEqual([0, 1, 1, 1]);
    expect(Array.from(start_clean(clip, own))).toEqual([1, 2, 3, 4]);
  });

  it('context_guide continues each piece as its source did; start_mask is the mask and the guide', () => {
    const mm = { ...m, features: { ...m.features, num_channels: 2 }, frame_time: ft };
    const src = Float32Array.from({ length: 40 }, (_, i) => i); // channel c, source frame s: 20 c + s
    // a keyframe (source 10 at output 5) and a piece (source 2..4 at output 9..11), width 2, 14 frames
    const g = context_guide(mm, src, [{ src_start: 10 * ft, src_end: 10 * ft, out_start: 5 * ft }, { src_start: 2 * ft, src_end: 4 * ft, out_start: 9 * ft }], 14, 2);
    const on = Array.from({ length: 14 }, (_, f) => f).filter((f) => g.guide[f] > 0.5);
    expect(on).toEqual([3, 4, 6, 7, 8, 12, 13]); // output 7 ties between the two: the earlier piece (source 12)
    expect(on.map((f) => g.x_guide[f])).toEqual([8, 9, 11, 12, 1, 5, 6]);
    expect(on.map((f) => g.x_guide[14 + f])).toEqual([28, 29, 31, 32, 21, 25, 26]);
    expect(context_guide(mm, src, [{ src_start: 0, src_end: 2 * ft, out_start: 2 * ft }], 5, 3).guide.some((v) => v > 0)).toBe(false); // before source 0: none
    expect(() => context_guide(mm, src, [{ src_start: 0, src_end: 30 * ft, out_start: 0 }], 40, 3)).toThrow(/source has frames 0 to 19/);
    // no width (what a request uses): two keyframes, source 10 at output 2 and 15 at output 11; the gap goes
    // from the first one's continuation to the second one's halfway
    const two = [{ src_start: 10 * ft, src_end: 10 * ft, out_start: 2 * ft }, { src_start: 15 * ft, src_end: 15 * ft, out_start: 11 * ft }];
    const w = context_guide(mm, src, two, 14);
    const all = Array.from({ length: 14 }, (_, f) => f).filter((f) => w.guide[f] > 0.5);
    expect(all).toEqual([0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 12, 13]);
    expect(all.map((f) => w.x_guide[f])).toEqual([8, 9, 11, 12, 13, 14, 11, 12, 13, 14, 16, 17]);
    const w3 = context_guide(mm, src, two, 14, 3);
    expect(Array.from({ length: 14 }, (_, f) => f).filter((f) => w3.guide[f] > 0.5)).toEqual([0, 1, 3, 4, 5, 8, 9, 10, 12, 13]);
    const k = { x_known: new Float32Array(4), mask: Float32Array.from([1, 0, 0, 0]), x_guide: new Float32Array(4), guide: Float32Array.from([0, 1, 0, 1]) };
    expect(Array.from(start_mask(k))).toEqual([1, 1, 0, 1]);
    expect(start_mask({ x_known: k.x_known, mask: k.mask })).toBe(k.mask);
  });

  it('keep_guide covers every channel of the frames the pieces map, with the source', () => {
    const L = 12, src = source(20);
    const g = keep_guide(m, src, [{ src_start: 2 * ft, src_end: 5 * ft, out_start: 4 * ft }], L);
    const S = 20;
    for (let c = 0; c < C; c++) {
      for (let i = 0; i < L; i++) {
        const inside = i >= 4 && i <= 7;
        expect(g.guide[c * L + i]).toBe(inside ? 1 : 0);
        if (inside) expect(g.x_guide[c * L + i]).toBe(src[c * S + i - 2]);
      }
    }
  });
});

describe('path_root', () => {
  it('the decoded root walks the path at the speed, facing along it (phi = 0)', () => {
    const L = 40, speed = 0.9, R = 0.6;
    for (const [pts, closed] of [[line_points(speed * ft * (L - 1)), false], [circle_points(R), true], [[[0, 0], [0.3, 0.4], [0.3, 1.5]], false]] as const) {
      const req = path_root(m, pts as number[][], L, speed, 0, closed);
      const x = denormalize(m, req.x_known, 1, L); // only the root path channels matter to the root's ground position
      const pose = decode(m, x, L, req.start);
      const J = pose.joints;
      let s = 0;
      for (let i = 0; i < L; i++) {
        // the root's ground position (x, z for Y-up) is the path point at arc length speed * ft * i
        const pa = pose.trans[i * J * 3], pb = pose.trans[i * J * 3 + 2];
        if (i > 0) s += Math.hypot(pa - pose.trans[(i - 1) * J * 3], pb - pose.trans[(i - 1) * J * 3 + 2]);
        expect(Math.abs(s - speed * ft * i)).toBeLessThan(speed * ft * 0.02 * (i + 1)); // chords of a polyline are a little shorter
      }
      if (closed) {
        // on the circle: distance R from its centre (R, 0)
        for (let i = 0; i < L; i++) expect(Math.abs(Math.hypot(pose.trans[i * J * 3] - R, pose.trans[i * J * 3 + 2]) - R)).toBeLessThan(1e-3 * R);
      }
      let fixed = 0;
      for (let c = 0; c < C; c++) fixed += req.mask[c * L];
      expect(fixed).toBe(3); // root_velocity (2) and yaw_rate, nothing else
    }
  });

  it('turns through a corner over several frames, and steadily round a circle (the heading smoothed over TURN_SECONDS)', () => {
    const yaw = m.features.slices.find((s) => s.kind === 'yaw_rate')!.offset;
    const rate = (req: { x_known: Float32Array }, L: number) =>
      Array.from({ length: L }, (_, i) => req.x_known[yaw * L + i] * m.normalization.std[yaw] + m.normalization.mean[yaw]);
    const corner = path_root(m, [[0, 0], [0, 1], [1, 1]], 60, 1);
    const r = rate(corner, 60);
    expect(corner.start.yaw).toBeCloseTo(0, 6);
    expect(r.slice(0, -1).reduce((a, b) => a + b, 0)).toBeCloseTo(Math.PI / 2, 3);
    expect(Math.max(...r.map(Math.abs))).toBeLessThan((0.2 * Math.PI) / 2);
    const circle = rate(path_root(m, circle_points(1), 300, 0.2, 0, true), 300).slice(10, -10);
    const mean = circle.reduce((a, b) => a + b, 0) / circle.length;
    expect(Math.min(...circle)).toBeGreaterThan(0.9 * mean);
    expect(Math.max(...circle)).toBeLessThan(1.1 * mean);
  });

  it('refuses fewer than two distinct points, a path too short for the motion, a speed of 0', () => {
    expect(() => path_root(m, [[0, 0]], 10, 1)).toThrow(/at least two distinct points, it has 1/);
    expect(() => clean_points([[0, 0], [0, 0]])).toThrow(/at least two distinct points, it has 1/);
    expect(() => path_root(m, [[0, 0], [0, 0.1]], 30, 1)).toThrow(/30 frames at speed 1 per second cover 0.9667 units, the path is only 0.1 long/);
    expect(() => path_root(m, line_points(5), 10, 0)).toThrow(/speed is 0/);
    expect(path_length(circle_points(1))).toBeCloseTo(128 * 2 * Math.sin(Math.PI / 128), 9); // 128 chords
  });

  it('clip_travel: a clip walking sideways has phi = pi / 2; a clip stepping back and forth phi = 0', () => {
    const F = 21, vel = m.features.slices.find((s) => s.kind === 'root_velocity')!;
    const clip = new Float32Array(C * F), { mean, std } = m.normalization;
    for (let c = 0; c < C; c++) for (let i = 0; i < F; i++) clip[c * F + i] = -mean[c] / std[c]; // zero everywhere
    for (let i = 0; i < F; i++) clip[vel.offset * F + i] = ((i % 2 ? -0.05 : 0.05) - mean[vel.offset]) / std[vel.offset];
    const still = clip_travel(m, clip);
    expect(still.perFrame).toBeCloseTo(0.05, 6);
    expect(still.phi).toBe(0); // net travel 0 < STILL x the mean speed
    for (let i = 0; i < F; i++) clip[vel.offset * F + i] = (0.05 - mean[vel.offset]) / std[vel.offset];
    const side = clip_travel(m, clip);
    expect(side.perFrame).toBeCloseTo(0.05, 6);
    expect(side.phi).toBeCloseTo(Math.PI / 2, 6);
  });

  it('walk_share: a clip walking has 1, one stepping back and forth about none; path_note says its feet slide', () => {
    const F = 21, vel = m.features.slices.find((s) => s.kind === 'root_velocity')!;
    const clip = new Float32Array(C * F), { mean, std } = m.normalization;
    for (let c = 0; c < C; c++) for (let i = 0; i < F; i++) clip[c * F + i] = -mean[c] / std[c]; // zero everywhere
    for (let i = 0; i < F; i++) clip[(vel.offset + 1) * F + i] = (0.05 - mean[vel.offset + 1]) / std[vel.offset + 1];
    expect(walk_share(m, clip)).toBeCloseTo(1, 5);
    expect(path_note(walk_share(m, clip))).toBe('');
    for (let i = 0; i < F; i++) clip[(vel.offset + 1) * F + i] = ((i % 2 ? -0.05 : 0.05) - mean[vel.offset + 1]) / std[vel.offset + 1];
    expect(walk_share(m, clip)).toBeCloseTo(0, 5); // 20 steps, 10 forward and 10 back
    expect(path_note(WALKS)).toBe('');
    expect(path_note(0.3)).toBe('; the clip\'s root does not walk (its steps lead one way on 30% of its track), so on a path its body is carried along and its feet slide');
  });
});

describe('the samplers with a request', () => {
  const B = 2, L = 16;
  const modes: [SamplerMode, number][] = [['ddim', 6], ['dpmpp2m', 6], ['ancestral', 1000]];
  const src = source(24);
  const one = keep_mask(m, src, [{ src_start: 0, src_end: 4 * ft, out_start: 0 }, { src_start: 10 * ft, src_end: 14 * ft, out_start: 11 * ft }], L);
  const known = tile_known(merge(one, keep_mask(m, src, [{ src_start: 20 * ft, src_end: 20 * ft, out_start: 7 * ft }], L, joint_channels(m, ['Head']))), B);

  for (const [mode, steps] of modes) {
    it(`${mode}: the fixed values come back exactly, the network calls are those of an unconditioned run`, async () => {
      const a = counted(blur), b = counted(blur);
      const z = await sample(a.net, diff, C, { batch: B, frames: L, steps, mode, seed: 3, known });
      const plain = await sample(b.net, diff, C, { batch: B, frames: L, steps, mode, seed: 3 });
      const { fixed, differ } = fixedValues(z, known);
      expect(fixed).toBeGreaterThan(0);
      expect(differ).toBe(0);
      expect(a.calls()).toBe(b.calls());
      // the generated values saw the fixed ones: they differ from the unconditioned run's
      let moved = 0;
      for (let i = 0; i < z.length; i++) if (known.mask[i] < 0.5 && Math.abs(z[i] - plain[i]) > 1e-4) moved++;
      expect(moved).toBeGreaterThan(0);
    });

    it(`${mode}: an all-zero mask gives the unconditioned result bit for bit, also from an SDEdit start`, async () => {
      const none: Known = { x_known: Float32Array.from({ length: B * C * L }, () => 5), mask: new Float32Array(B * C * L) };
      expect(Array.from(await sample(blur, diff, C, { batch: B, frames: L, steps, mode, seed: 4, known: none })))
        .toEqual(Array.from(await sample(blur, diff, C, { batch: B, frames: L, steps, mode, seed: 4 })));
      const x0 = source(L * B, 3).subarray(0, B * C * L);
      const sd = { startStep: 400, startX0: x0 };
      expect(Array.from(await sample(blur, diff, C, { batch: B, frames: L, steps, mode, seed: 4, known: none, ...sd })))
        .toEqual(Array.from(await sample(blur, diff, C, { batch: B, frames: L, steps, mode, seed: 4, ...sd })));
    });
  }

  it('an SDEdit start begins from mask * x_known + (1 - mask) * x_clip, and keeps the fixed values', async () => {
    const x0 = source(L * B, 3).subarray(0, B * C * L);
    const starts: Float32Array[] = [];
    const spy: Net = async (x, t, b, c, l) => { if (!starts.length) starts.push(x.slice()); return blur(x, t, b, c, l); };
    const z = await sample(spy, diff, C, { batch: B, frames: L, steps: 6, mode: 'ddim', seed: 5, startStep: 10, startX0: x0, known });
    const start = inpaint_x0(x0, known, new Float32Array(x0.length));
    const ab = diff.alphas_cumprod[10];
    const again: Float32Array[] = [];
    const spy2: Net = async (x, t, b, c, l) => { if (!again.length) again.push(x.slice()); return blur(x, t, b, c, l); };
    await sample(spy2, diff, C, { batch: B, frames: L, steps: 6, mode: 'ddim', seed: 5, startStep: 10, startX0: start });
    expectClose(starts[0], again[0], 0, 'x_t0');
    expect(Math.sqrt(ab)).toBeGreaterThan(0.99);
    expect(fixedValues(z, known).differ).toBe(0);
  });

  it('a seamless loop (loopNet) is inpainted on the sampler\'s state, not on the padded input', async () => {
    const z = await sample(loopNet(blur, 3), diff, C, { batch: B, frames: L, steps: 6, mode: 'dpmpp2m', seed: 6, known });
    expect(fixedValues(z, known).differ).toBe(0);
  });

  it('refuses a request of the wrong size', async () => {
    await expect(sample(blur, diff, C, { batch: B, frames: L, steps: 3, mode: 'ddim', seed: 1, known: one }))
      .rejects.toThrow(`known has x_known of ${C * L} and mask of ${C * L} values, expected B * C * L = ${B * C * L}`);
  });
});

describe('seamless joins (joins.ts, inertialization on the generated side)', () => {
  const signal = (L: number, k = 0) => Float32Array.from({ length: L }, (_, t) => Math.sin(0.3 * t + k) + 0.02 * t);
  const maskOf = (L: number, on: (i: number) => boolean) => Float32Array.from({ length: L }, (_, i) => (on(i) ? 1 : 0));

  it('ease is 1 then 0, falling, with flat ends', () => {
    expect(ease(0)).toBe(1);
    expect(ease(1)).toBe(0);
    expect(ease(1.5)).toBe(0);
    let prev = 1, steepest = 0;
    for (let i = 1; i <= 1000; i++) {
      const e = ease(i / 1000);
      expect(e).toBeLessThanOrEqual(prev);
      steepest = Math.max(steepest, (prev - e) * 1000);
      prev = e;
    }
    expect(steepest).toBeLessThan(1.876);
    expect((1 - ease(1e-3)) / 1e-3).toBeLessThan(1e-2);
    expect(ease(1 - 1e-3) / 1e-3).toBeLessThan(1e-2);
  });

  it('join_width is the receptive field less one', () => {
    expect(join_width({ model: { ...m.model, receptive_field: 13 } })).toBe(12);
    expect(join_width({ model: { ...m.model, receptive_field: 85 } })).toBe(84);
  });

  it('a kept run ending: the first generated frame continues the run\'s own step, the offset fades in W frames', () => {
    const L = 40, k = 9, W = 8, kept = signal(L), x = kept.slice();
    for (let i = k + 1; i < L; i++) x[i] += 3;
    const z = blend_joins(x.slice(), maskOf(L, (i) => i <= k), L, W);
    for (let i = 0; i <= k; i++) expect(z[i]).toBe(x[i]);
    expect(Math.abs(z[k + 1] - (2 * x[k] - x[k - 1]))).toBeLessThan(1e-6);
    for (let i = k + W + 1; i < L; i++) expect(z[i]).toBe(x[i]);
    let worst = 0, gen = 0;
    for (let i = k; i < L - 1; i++) {
      worst = Math.max(worst, Math.abs(z[i + 1] - z[i]));
      gen = Math.max(gen, Math.abs(kept[i + 1] - kept[i]));
    }
    expect(worst).toBeLessThanOrEqual(gen + (3 * 1.875) / W + 1e-5);
    expect(Math.abs(x[k + 1] - x[k])).toBeGreaterThan(2.5);
  });

  it('generated frames entering a kept run are mirrored; a short gap\'s two joins add and both land', () => {
    const L = 24, x = Float64Array.from(signal(L, 2)), on = maskOf(L, (i) => i < 8 || i >= 14);
    [1, -0.5, 2, 0.3, -1, 0.7].forEach((d, j) => { x[8 + j] += d; });
    const off = row_offsets(x, on, 0, L, 12);
    for (let i = 0; i < L; i++) if (on[i]) expect(off[i]).toBe(0);
    expect(Math.abs(x[8] + off[8] - (2 * x[7] - x[6]))).toBeLessThan(1e-12);
    expect(Math.abs(x[13] + off[13] - (2 * x[14] - x[15]))).toBeLessThan(1e-12);
  });

  it('a keyframe is passed through along its neighbours\' step', () => {
    const L = 30, k = 15, x = signal(L, 3);
    x[k] += 1.5;
    const z = blend_joins(x.slice(), maskOf(L, (i) => i === k), L, 6);
    expect(z[k]).toBe(x[k]);
    expect(Math.abs((z[k + 1] - z[k]) - (z[k] - z[k - 1]))).toBeLessThan(1e-5);
    expect(Math.abs((z[k + 1] - z[k]) - 0.5 * (x[k + 1] - x[k - 1]))).toBeLessThan(1e-5);
  });

  it('kept values are exact, and nothing changes without a join (no fixed frames, or fixed on every frame)', () => {
    const L = 30, rows = 6, z = Float32Array.from({ length: rows * L }, (_, i) => Math.sin(1.7 * i) * 2);
    z[3 * L + 3] = -0;
    const mask = new Float32Array(rows * L);
    for (let r = 0; r < 3; r++) for (let i = 4; i < 10; i++) mask[r * L + i] = 1;
    for (let i = 0; i < L; i++) mask[4 * L + i] = 1;
    const out = blend_joins(z, mask, L, 7, new Float32Array(z.length));
    let moved = 0;
    for (let i = 0; i < z.length; i++) {
      if (mask[i] > 0.5 || i >= 3 * L) expect(Object.is(out[i], z[i])).toBe(true);
      else if (out[i] !== z[i]) moved++;
    }
    expect(moved).toBeGreaterThan(0);
    for (const fill of [0, 1]) {
      const same = blend_joins(z, new Float32Array(z.length).fill(fill), L, 7, new Float32Array(z.length));
      for (let i = 0; i < z.length; i++) expect(Object.is(same[i], z[i])).toBe(true);
    }
    expect(() => blend_joins(z, mask.subarray(0, L), L, 7)).toThrow('blend_joins');
  });

  it('an all-zero mask after sampling and smoothing is the unconditioned motion bit for bit', async () => {
    const B = 2, L = 16, none: Known = { x_known: new Float32Array(B * C * L).fill(5), mask: new Float32Array(B * C * L) };
    const plain = smoothTime(await sample(blur, diff, C, { batch: B, frames: L, steps: 4, mode: 'ddim', seed: 8 }), L, 1.5, false);
    const z = restore_and_blend(smoothTime(await sample(blur, diff, C, { batch: B, frames: L, steps: 4, mode: 'ddim', seed: 8, known: none }), L, 1.5, false),
      none, L, join_width(m));
    expect(Array.from(z)).toEqual(Array.from(plain));
  });

  it('restore_and_blend puts the fixed values back, then blends the joins', async () => {
    const B = 2, L = 16, src = source(24);
    const known = tile_known(keep_mask(m, src, [{ src_start: 0, src_end: 4 * ft, out_start: 0 }, { src_start: 10 * ft, src_end: 14 * ft, out_start: 11 * ft }], L), B);
    const z = smoothTime(await sample(blur, diff, C, { batch: B, frames: L, steps: 4, mode: 'ddim', seed: 9, known }), L, 1.5, false);
    const restored = inpaint_x0(z, known, new Float32Array(z.length));
    const out = restore_and_blend(z.slice(), known, L, join_width(m));
    expectClose(out, blend_joins(restored, known.mask, L, join_width(m), new Float32Array(z.length)), 0, 'restore then blend');
    expect(fixedValues(out, known).differ).toBe(0);
  });
});

describe('after foot locking', () => {
  it('restore_fixed_rotations puts back the fixed joints\' rotations on their fixed frames only', () => {
    const L = 4, J = m.skeleton.names.length;
    const pose = (v: number): LocalPose => ({ frames: L, joints: J, trans: new Float64Array(L * J * 3), rots: new Float64Array(L * J * 9).fill(v) });
    const raw = pose(1), locked = pose(2);
    const k = keep_mask(m, source(L), [{ src_start: ft, src_end: 2 * ft, out_start: ft }], L, joint_channels(m, ['Head']));
    const out = restore_fixed_rotations(m, raw, locked, k.mask);
    for (let f = 0; f < L; f++) {
      for (let j = 0; j < J; j++) expect(out.rots[(f * J + j) * 9]).toBe(j === 3 && (f === 1 || f === 2) ? 1 : 2);
    }
  });
});

goldenSuite('inpaint.json', (doc) => {
  const clip = Float32Array.from(flat(JSON.parse(readFileSync(resolve(VECTORS, 'sdedit.json'), 'utf8')).run.clip));
  const F = clip.length / C;
  const piecesOf = (ps: number[][]) => ps.map(([a, b, o]) => ({ src_start: a, src_end: b, out_start: o }));
  const channelList = (ch: Uint8Array) => Array.from(ch).flatMap((v, c) => (v ? [c] : []));

  it('blend_joins gives Python\'s join blend within 1e-4, the fixed values exact', () => {
    const j = doc.joins, L = j.z[0][0].length, z = Float32Array.from(flat(j.z)), mask = Float32Array.from(flat(j.mask));
    const out = blend_joins(z, mask, L, j.width, new Float32Array(z.length));
    expectClose(out, flat(j.out), 1e-4, 'joins.out');
    for (let i = 0; i < z.length; i++) if (mask[i] > 0.5) expect(out[i]).toBe(z[i]);
  });

  it('keep_mask gives Python\'s masks and known values, and refuses what Python refuses', () => {
    expect(doc.frame_time).toBe(ft);
    for (const k of doc.keep) {
      const r = keep_mask(m, clip, piecesOf(k.pieces), k.frames, k.joints ? joint_channels(m, k.joints) : null);
      expect(Array.from(r.mask)).toEqual(flat(k.mask));
      expectClose(r.x_known, flat(k.x_known), 1e-6, `x_known of ${JSON.stringify(k.pieces)}`);
      const g = context_guide(m, clip, piecesOf(k.pieces), k.frames, k.context.width);
      const on = Array.from({ length: k.frames }, (_, f) => f).filter((f) => g.guide[f] > 0.5); // channel 0: every channel alike
      expect(on).toEqual(k.context.frames);
      expectClose(g.x_guide, flat(k.context.x_guide), 1e-6, `context of ${JSON.stringify(k.pieces)}`);
    }
    for (const r of doc.refused) expect(() => keep_mask(m, clip, piecesOf(r.pieces), r.frames), r.why).toThrow();
  });

  it('joint_channels and the meeting joints\' free channels match Python', () => {
    for (const j of doc.joint_sets) {
      expect(channelList(joint_channels(m, j.joints))).toEqual(j.channels);
      // combine_parts leaves exactly the meeting channels free
      const k = combine_parts(m, clip, clip, j.joints);
      expect(Array.from({ length: C }, (_, c) => c).filter((c) => k.mask[c * F] === 0)).toEqual(j.meeting_channels);
    }
  });

  it('inpaint_x0, clip_travel and path_root match Python', () => {
    const t = doc.inpaint_x0;
    expectClose(inpaint_x0(Float32Array.from(flat(t.x0)), { x_known: Float32Array.from(flat(t.x_known)), mask: Float32Array.from(flat(t.mask)) }),
      flat(t.out), 1e-6, 'inpaint_x0');
    const travel = clip_travel(m, clip), p = doc.paths;
    expect(travel.perFrame).toBeCloseTo(p.clip_travel.speed_per_frame, 5);
    expect(travel.phi).toBeCloseTo(p.clip_travel.phi, 5);
    for (const c of p.cases) {
      // the file rounds points to 7 digits: the circle is made again exactly (a frame landing next to a
      // vertex would otherwise change segment), and compared with the file's
      const pts = c.path === 'circle:20' ? circle_points(20) : c.points;
      expectClose(pts.flat(), flat(c.points), 1e-4, `${c.path} points`);
      const r = path_root(m, pts, c.frames, c.speed, c.phi, c.closed);
      const L = c.frames;
      expect(Array.from({ length: C }, (_, q) => q).filter((q) => r.mask[q * L] === 1)).toEqual(c.mask_channels);
      // within 1e-4 of the value's size: the file holds 7 significant digits, and a normalized yaw rate reaches thousands
      const got = p.channels.flatMap((q: number) => Array.from(r.x_known.subarray(q * L, (q + 1) * L))), want = flat(c.x_known);
      expectClose(got.map((v: number, i: number) => v / Math.max(1, Math.abs(want[i]))), want.map((v) => v / Math.max(1, Math.abs(v))), 1e-4, `${c.path} x_known`);
      expectClose(r.start.position, c.start.position, 1e-5, `${c.path} start`);
      expect(r.start.yaw).toBeCloseTo(c.start.yaw, 6);
    }
    expect(path_root(m, line_points(p.clip_travel.speed_per_second * ft * 15), 16, p.clip_travel.speed_per_second, travel.phi).start.yaw).toBeCloseTo(-travel.phi, 9);
  });

  describe('runs of the tiny model with the mask match Python within 1e-4', async () => {
    const r = doc.runs, B = r.batch, L = r.frames;
    const whole = keep_mask(m, clip, piecesOf(r.mask_pieces.whole), L);
    const part = keep_mask(m, clip, piecesOf(r.mask_pieces.joints.pieces), L, joint_channels(m, r.mask_pieces.joints.names));
    const one = merge(whole, part);
    const pieces = piecesOf([...r.mask_pieces.whole, ...r.mask_pieces.joints.pieces]);
    const ctx = context_guide(m, clip, pieces, L, r.context_width), own = keep_guide(m, clip, pieces, L);
    const both = merge({ x_known: ctx.x_guide, mask: ctx.guide }, { x_known: own.x_guide, mask: own.guide });
    const guided = { x_guide: both.x_known, guide: both.mask };
    const known = tile_known({ ...one, ...guided }, B);
    const tiny = async () => {
      ort.env.wasm.numThreads = 1;
      const session = await ort.InferenceSession.create(readFileSync(resolve(VECTORS, 'tiny', 'model.onnx')));
      return ortNet(ort, session, m);
    };

    it('the request is Python\'s', () => {
      expect(r.join_width).toBe(join_width(m));
      expect(Array.from(one.mask)).toEqual(flat(r.mask));
      expectClose(one.x_known, flat(r.x_known), 1e-6, 'x_known');
      expect(Array.from(guided.guide)).toEqual(flat(r.guide));
      expectClose(guided.x_guide, flat(r.x_guide), 1e-6, 'x_guide');
    });

    for (const mode of ['ddim', 'dpmpp2m'] as const) {
      it(`${mode}, ${r.steps} network calls`, async () => {
        const z = await sample(await tiny(), diff, C, { batch: B, frames: L, steps: r.steps, mode, seed: r.seed, known, joinWidth: r.join_width });
        expectClose(z, flat(r[mode].final), 1e-4, `${mode} final`);
        expect(fixedValues(z, known).differ).toBe(0);
      });
    }

    it('DDIM from an SDEdit start at variety 0.5', async () => {
      const t0 = varietyStep(r.sdedit.variety, m.diffusion.timesteps)!;
      expect(t0).toBe(r.sdedit.t0);
      const x0 = new Float32Array(B * C * L), noise = new Float32Array(B * C * L);
      for (let b = 0; b < B; b++) {
        clipWindow(clip, C, F, L, clipOffset(sampleSeed(r.seed, b), F), x0, b * C * L);
        fillNoise(noise.subarray(b * C * L, (b + 1) * C * L), sampleSeed(r.seed, b), 0, C, L);
      }
      expectClose(q_sample(diff, blend_joins(start_clean(x0, known), start_mask(known), L, r.join_width), t0, noise), flat(r.sdedit.x_start), 1e-5, 'x_start');
      const z = await sample(await tiny(), diff, C, { batch: B, frames: L, steps: r.steps, mode: 'ddim', seed: r.seed, startStep: t0, startX0: x0, known, joinWidth: r.join_width });
      expectClose(z, flat(r.sdedit.final), 1e-4, 'sdedit final');
    });
  });
});

describe('a motion as a source (features_with_rotations)', () => {
  it('writes the changed joints\' rotations into their slices, leaving every other channel as it was', () => {
    const L = 5, z = source(L, 4);
    const raw = decode(m, denormalize(m, z, 1, L), L), J = raw.joints;
    const rots = raw.rots.slice(), head = 3, c = Math.cos(0.3), s = Math.sin(0.3);
    for (let f = 0; f < L; f++) rots.set([c, -s, 0, s, c, 0, 0, 0, 1], (f * J + head) * 9); // Head turned about Z
    const pose = { ...raw, rots };
    expect(features_with_rotations(m, z, raw, raw)).toBe(z);
    const out = features_with_rotations(m, z, raw, pose);
    const slice = m.features.slices.find((q) => q.kind === 'rotation' && q.joint === head)!;
    for (let ch = 0; ch < C; ch++) {
      const inside = ch >= slice.offset && ch < slice.offset + slice.size;
      for (let i = 0; i < L; i++) if (!inside) expect(out[ch * L + i]).toBe(z[ch * L + i]);
    }
    const back = decode(m, denormalize(m, out, 1, L), L);
    expectClose(back.rots, pose.rots, 1e-5, 'decoded rotations');
  });
});

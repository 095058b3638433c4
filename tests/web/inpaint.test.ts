import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import {
  circle_points, clean_points, clip_travel, combine_parts, decode, denormalize, inpaint_x0, joint_channels, keep_mask, line_points, loopNet,
  clipOffset, clipWindow, fillNoise, makeDiffusion, meeting_joints, merge, ortNet, parseManifest, path_length, path_root, q_sample,
  restore_fixed_rotations, sample, sampleSeed, tile_known, varietyStep, with_rotations,
  type Known, type LocalPose, type Net, type SamplerMode,
} from '../../web/src/core';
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

  it('keep_mask gives Python\'s masks and known values, and refuses what Python refuses', () => {
    expect(doc.frame_time).toBe(ft);
    for (const k of doc.keep) {
      const r = keep_mask(m, clip, piecesOf(k.pieces), k.frames, k.joints ? joint_channels(m, k.joints) : null);
      expect(Array.from(r.mask)).toEqual(flat(k.mask));
      expectClose(r.x_known, flat(k.x_known), 1e-6, `x_known of ${JSON.stringify(k.pieces)}`);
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
    const known = tile_known(one, B);
    const tiny = async () => {
      ort.env.wasm.numThreads = 1;
      const session = await ort.InferenceSession.create(readFileSync(resolve(VECTORS, 'tiny', 'model.onnx')));
      return ortNet(ort, session, m);
    };

    it('the request is Python\'s', () => {
      expect(Array.from(one.mask)).toEqual(flat(r.mask));
      expectClose(one.x_known, flat(r.x_known), 1e-6, 'x_known');
    });

    for (const mode of ['ddim', 'dpmpp2m'] as const) {
      it(`${mode}, ${r.steps} network calls`, async () => {
        const z = await sample(await tiny(), diff, C, { batch: B, frames: L, steps: r.steps, mode, seed: r.seed, known });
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
      expectClose(q_sample(diff, inpaint_x0(x0, known, new Float32Array(x0.length)), t0, noise), flat(r.sdedit.x_start), 1e-5, 'x_start');
      const z = await sample(await tiny(), diff, C, { batch: B, frames: L, steps: r.steps, mode: 'ddim', seed: r.seed, startStep: t0, startX0: x0, known });
      expectClose(z, flat(r.sdedit.final), 1e-4, 'sdedit final');
    });
  });
});

describe('a motion as a source (with_rotations)', () => {
  it('writes the changed joints\' rotations into their slices, leaving every other channel as it was', () => {
    const L = 5, z = source(L, 4);
    const raw = decode(m, denormalize(m, z, 1, L), L), J = raw.joints;
    const rots = raw.rots.slice(), head = 3, c = Math.cos(0.3), s = Math.sin(0.3);
    for (let f = 0; f < L; f++) rots.set([c, -s, 0, s, c, 0, 0, 0, 1], (f * J + head) * 9); // Head turned about Z
    const pose = { ...raw, rots };
    expect(with_rotations(m, z, raw, raw)).toBe(z);
    const out = with_rotations(m, z, raw, pose);
    const slice = m.features.slices.find((q) => q.kind === 'rotation' && q.joint === head)!;
    for (let ch = 0; ch < C; ch++) {
      const inside = ch >= slice.offset && ch < slice.offset + slice.size;
      for (let i = 0; i < L; i++) if (!inside) expect(out[ch * L + i]).toBe(z[ch * L + i]);
    }
    const back = decode(m, denormalize(m, out, 1, L), L);
    expectClose(back.rots, pose.rots, 1e-5, 'decoded rotations');
  });
});

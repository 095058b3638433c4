/**
 * Seamless loops: motions whose last frame flows into their first.
 *
 * loopNet(net, pad) wraps any Net so that it sees its input as a circle in time: before each
 * call x (B, C, L) is padded circularly with `pad` frames on each side (frame -1 is frame L-1,
 * frame L is frame 0), and the output is cropped back to the middle L frames. The sampler's
 * state and noise stay (B, C, L). With pad >= (receptive_field - 1) / 2 every output frame sees
 * only real (wrapped) frames, so the wrapped network is exactly a circular one: shifting the
 * input in time shifts the output the same way, and the loop point is like any other frame.
 * Use it anywhere a Net goes: `sample(loopNet(net, loopPad(manifest)), diff, C, opts)`.
 *
 * Root travel: the features hold per-frame root velocities, so a looped motion also says how the
 * root moves from frame L-1 on to the next cycle's frame 0. decodeLoop() decodes one extra frame
 * (frame L = frame 0 again) to get that step and returns the cycle transform G (a turn about the
 * up axis and a ground displacement): the k-th repetition of the motion is G^k applied to it, so
 * a walker keeps walking forward across the loop point instead of jumping back.
 */
import { decode, type LocalPose } from './features';
import { groundIndices } from './ground';
import type { Manifest } from './manifest';
import type { Net } from './sampler';

/** Frames of circular padding for a manifest's network: ceil(receptive_field / 2). */
export function loopPad(m: Pick<Manifest, 'model'>): number {
  return Math.ceil(m.model.receptive_field / 2);
}

/**
 * A Net that treats time as circular (see the file comment). The returned array is reused by
 * the next call of the same wrapped net (the sampler reads it before calling again).
 */
export function loopNet(net: Net, pad: number): Net {
  if (!(Number.isInteger(pad) && pad >= 0)) throw new Error(`loopNet: pad is ${pad}, expected a whole number >= 0`);
  let padded = new Float32Array(0), out = new Float32Array(0);
  return async (x, t, B, C, L) => {
    if (pad === 0) return net(x, t, B, C, L);
    const Lp = L + 2 * pad;
    if (padded.length !== B * C * Lp) padded = new Float32Array(B * C * Lp);
    if (out.length !== B * C * L) out = new Float32Array(B * C * L);
    for (let r = 0; r < B * C; r++) {
      const src = r * L, dst = r * Lp;
      padded.set(x.subarray(src, src + L), dst + pad);
      // Frame i of the padded row is frame (i - pad) mod L; pad may exceed L for short motions.
      for (let i = 0; i < pad; i++) {
        padded[dst + pad - 1 - i] = x[src + (((L - 1 - i) % L) + L) % L];
        padded[dst + pad + L + i] = x[src + (i % L)];
      }
    }
    const y = await net(padded, t, B, C, Lp);
    if (y.length !== B * C * Lp) throw new Error(`loopNet: the network returned ${y.length} values, expected B * C * (L + 2 pad) = ${B * C * Lp}`);
    for (let r = 0; r < B * C; r++) out.set(y.subarray(r * Lp + pad, r * Lp + pad + L), r * L);
    return out;
  };
}

/** The planar rigid motion from one repetition of a looped motion to the next. */
export interface Cycle {
  /** Turn per cycle, radians about the up axis (counter-clockwise in ground (a, b)). */
  yaw: number;
  /** Ground displacement per cycle (a, b), file units: G(p) = R(yaw) p + (da, db). */
  da: number;
  db: number;
}

/**
 * Decode one looped motion, features (C, L) denormalized, and its cycle transform. The pose has
 * L frames starting at the origin with yaw 0 (like core decode without a start).
 */
export function decodeLoop(m: Pick<Manifest, 'features' | 'skeleton'>, x: ArrayLike<number>, L: number): { pose: LocalPose; cycle: Cycle } {
  const C = m.features.num_channels;
  if (x.length !== C * L) throw new Error(`decodeLoop: ${x.length} values, expected num_channels * frames = ${C} * ${L}`);
  const ext = new Float64Array(C * (L + 1));
  for (let c = 0; c < C; c++) {
    for (let i = 0; i < L; i++) ext[c * (L + 1) + i] = x[c * L + i];
    ext[c * (L + 1) + L] = x[c * L];
  }
  const full = decode(m, ext, L + 1);
  const J = full.joints;
  const pose: LocalPose = { frames: L, joints: J, trans: full.trans.slice(0, L * J * 3), rots: full.rots.slice(0, L * J * 9) };
  const up = m.features.up_axis, [ia, ib] = groundIndices(up);
  // Q = R_root(L) R_root(0)^T; its turn in the ground plane is atan2(Q[b][a], Q[a][a]).
  const r0 = 0, rL = L * J * 9, R = full.rots;
  const q = (row: number, col: number) => {
    let s = 0;
    for (let k = 0; k < 3; k++) s += R[rL + row * 3 + k] * R[r0 + col * 3 + k];
    return s;
  };
  const yaw = Math.atan2(q(ib, ia), q(ia, ia));
  const c = Math.cos(yaw), s = Math.sin(yaw);
  const p0a = full.trans[ia], p0b = full.trans[ib];
  const pLa = full.trans[L * J * 3 + ia], pLb = full.trans[L * J * 3 + ib];
  return { pose, cycle: { yaw, da: pLa - (c * p0a - s * p0b), db: pLb - (s * p0a + c * p0b) } };
}

/** G^k as (cos, sin, ta, tb): rotation by k yaw, then the sum of the first k displacements. */
export function cyclePower(cycle: Cycle, k: number, out: Float64Array = new Float64Array(4)): Float64Array {
  const th = k * cycle.yaw;
  out[0] = Math.cos(th);
  out[1] = Math.sin(th);
  // sum_{i<k} R^i d = (1 - e^{ik yaw}) / (1 - e^{i yaw}) d, as complex numbers; k d when yaw ~ 0.
  if (Math.abs(cycle.yaw) < 1e-9) {
    out[2] = k * cycle.da;
    out[3] = k * cycle.db;
    return out;
  }
  const nr = 1 - out[0], ni = -out[1];
  const dr = 1 - Math.cos(cycle.yaw), di = -Math.sin(cycle.yaw);
  const den = dr * dr + di * di;
  const fr = (nr * dr + ni * di) / den, fi = (ni * dr - nr * di) / den;
  out[2] = fr * cycle.da - fi * cycle.db;
  out[3] = fi * cycle.da + fr * cycle.db;
  return out;
}

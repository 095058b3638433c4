/**
 * Feet and planted frames, a port of trainer/motion/contacts.py (the rule is in
 * shared/FOOTLOCK.md). Points are the joints then the End Sites (joint order), positions
 * (F, J + E, 3) in file units; c = CONTACT_FRACTION x the rest size.
 */
import { rotationOrder } from './features';
import type { Skeleton } from './manifest';

/** c = CONTACT_FRACTION x rest size, as trainer/motion/features.py. */
export const CONTACT_FRACTION = 0.08;
export const ENTER_HEIGHT = 0.25;
export const ENTER_SPEED = 4.0;
export const EXIT_HEIGHT = 0.5;
export const STILL_QUANTILE = 0.25;
export const STILL_SPEED = 1.25;

/** One leg: chain from its top down to the foot joint (>= 2 joints), the foot's tips (indices into J + E) and their floors (file units). */
export interface Leg {
  chain: number[];
  points: number[];
  floors: number[];
}

/** The feet of a skeleton: up axis, threshold c (file units), legs. */
export interface Feet {
  up_axis: 1 | 2;
  threshold: number;
  legs: Leg[];
}

/** (J + E) the joint each point belongs to: a joint itself, an End Site its parent. */
export function pointJoints(skel: Skeleton): number[] {
  return [...skel.names.map((_, j) => j), ...skel.end_sites.map((e) => e.parent)];
}

/** Rest-pose positions of the joints then End Sites (offsets only), (J + E, 3). */
export function restPositions(skel: Skeleton): Float64Array {
  const J = skel.names.length, E = skel.end_sites.length;
  const out = new Float64Array((J + E) * 3);
  for (let j = 0; j < J; j++) {
    const p = skel.parents[j];
    for (let k = 0; k < 3; k++) out[j * 3 + k] = skel.offsets[j][k] + (p >= 0 ? out[p * 3 + k] : 0);
  }
  skel.end_sites.forEach((e, i) => {
    for (let k = 0; k < 3; k++) out[(J + i) * 3 + k] = out[e.parent * 3 + k] + e.offset[k];
  });
  return out;
}

/** Diagonal of the rest pose's bounding box, file units; 1 for a single point (Skeleton.rest_size). */
export function restSize(skel: Skeleton): number {
  const r = restPositions(skel), n = r.length / 3;
  let s = 0;
  for (let k = 0; k < 3; k++) {
    let lo = Infinity, hi = -Infinity;
    for (let i = 0; i < n; i++) { lo = Math.min(lo, r[i * 3 + k]); hi = Math.max(hi, r[i * 3 + k]); }
    s += (hi - lo) * (hi - lo);
  }
  const size = Math.sqrt(s);
  return size > 1e-9 ? size : 1.0;
}

function threeAxis(skel: Skeleton, j: number): boolean {
  const o = rotationOrder(skel, j);
  return o.length === 3 && new Set(o).size === 3;
}

/** numpy's default (linear) percentile of the values, q in [0, 1]. */
export function quantile(values: number[], q: number): number {
  const x = [...values].sort((a, b) => a - b);
  const pos = q * (x.length - 1), lo = Math.floor(pos), hi = Math.min(lo + 1, x.length - 1);
  return x[lo] + (x[hi] - x[lo]) * (pos - lo);
}

/** Speed (file units per second) of point k at every frame of points (F, K, 3), by np.gradient. */
export function pointSpeeds(points: ArrayLike<number>, frames: number, K: number, k: number, fps: number): Float64Array {
  const out = new Float64Array(frames);
  if (frames < 2) return out;
  for (let t = 0; t < frames; t++) {
    const a = t === 0 ? 0 : t - 1, b = t === frames - 1 ? frames - 1 : t + 1, div = b - a === 2 ? 2 : 1;
    let s = 0;
    for (let i = 0; i < 3; i++) {
      const d = (points[(b * K + k) * 3 + i] - points[(a * K + k) * 3 + i]) / div;
      s += d * d;
    }
    out[t] = Math.sqrt(s) * fps;
  }
  return out;
}

/** Whether every point of each joint's subtree is a ground point (contacts.py _grounded). */
function groundedSubtrees(skel: Skeleton, ground: boolean[]): boolean[] {
  const J = skel.names.length, owner = pointJoints(skel), out = ground.slice(0, J);
  for (let k = J; k < owner.length; k++) out[owner[k]] = out[owner[k]] && ground[k];
  for (let j = J - 1; j > 0; j--) out[skel.parents[j]] = out[skel.parents[j]] && out[j];
  return out;
}

/** Joints from below where the leg meets the body down to `leaf` (contacts.py leg_chain). */
export function legChain(skel: Skeleton, leaf: number, children: number[][], sizes: number[], grounded: boolean[]): number[] {
  const chain = [leaf];
  let a = skel.parents[leaf];
  while (a > 0 && threeAxis(skel, a) && children[a].filter((ch) => sizes[ch] >= 2 && !grounded[ch]).length < 2) {
    chain.unshift(a);
    a = skel.parents[a];
  }
  return chain;
}

/** The feet of `skel` from the reference clip's points (F, J + E, 3) at `fps`: Feet, or a one-line reason. */
export function findFeet(skel: Skeleton, refPoints: ArrayLike<number>, frames: number, up: 1 | 2, fps: number): Feet | string {
  const J = skel.names.length, owner = pointJoints(skel), K = owner.length;
  const low = new Float64Array(K).fill(Infinity);
  for (let t = 0; t < frames; t++) for (let k = 0; k < K; k++) low[k] = Math.min(low[k], refPoints[(t * K + k) * 3 + up]);
  const c = CONTACT_FRACTION * restSize(skel);
  const lowest = Math.min(...low);
  const ground = Array.from(low, (v, k) => k > 0 && v - lowest <= c);
  const sizes = new Array<number>(J).fill(1);
  for (let j = J - 1; j > 0; j--) sizes[skel.parents[j]] += sizes[j];
  const children: number[][] = skel.names.map(() => []);
  for (let j = 1; j < J; j++) children[skel.parents[j]].push(j);
  const grounded = groundedSubtrees(skel, ground);
  const feet = new Map<number, { chain: number[]; tips: number[] }>();
  const used = new Set<number>();
  let near = 0, still = 0;
  for (let leaf = 1; leaf < J; leaf++) {
    const candidates = owner.flatMap((o, k) => (o === leaf && ground[k] ? [k] : []));
    if (children[leaf].length || !candidates.length || !threeAxis(skel, leaf)) continue;
    let tip = -1, best = -1;
    for (const k of candidates) {
      const sp = pointSpeeds(refPoints, frames, K, k, fps);
      let n = 0;
      for (let t = 0; t < frames; t++) if (refPoints[(t * K + k) * 3 + up] - low[k] <= ENTER_HEIGHT * c && sp[t] <= ENTER_SPEED * c) n++;
      if (n >= best) { best = n; tip = k; }
    }
    near++;
    const speed = pointSpeeds(refPoints, frames, K, tip, fps), lowSpeeds: number[] = [];
    for (let t = 0; t < frames; t++) if (refPoints[(t * K + tip) * 3 + up] - low[tip] <= ENTER_HEIGHT * c) lowSpeeds.push(speed[t]);
    if (quantile(lowSpeeds, STILL_QUANTILE) > STILL_SPEED * c) continue;
    still++;
    const chain = legChain(skel, leaf, children, sizes, grounded);
    if (chain.length < 2) continue;
    const top = chain.length >= 3 ? 2 : 1;
    let f = chain.length - 1;
    while (f - 1 >= top && ground[chain[f - 1]]) f--;
    const foot = chain[f], leg = chain.slice(0, f + 1);
    const have = feet.get(foot);
    if (have) have.tips.push(tip);
    else if (!leg.some((j) => used.has(j))) {
      feet.set(foot, { chain: leg, tips: [tip] });
      leg.forEach((j) => used.add(j));
    }
  }
  const legs = [...feet.keys()].sort((a, b) => a - b).map((f) => {
    const { chain, tips } = feet.get(f)!;
    return { chain, points: tips, floors: tips.map((k) => low[k]) };
  });
  if (!legs.length) {
    if (near === 0) return 'no feet: no limb end comes near the ground';
    if (still === 0) return 'no feet: no limb end near the ground ever stands still on it in the clip';
    return 'no feet: no limb end standing on the ground has a leg of two joints above it to bend';
  }
  return { up_axis: up, threshold: c, legs };
}

/** Per leg, (F, P) planted flags (row-major Uint8Array) of its points in `points` (F, J + E, 3) at `fps`. */
export function plantedFrames(points: ArrayLike<number>, frames: number, K: number, feet: Feet, fps: number): Uint8Array[] {
  const c = feet.threshold, up = feet.up_axis;
  return feet.legs.map((leg) => {
    const P = leg.points.length, on = new Uint8Array(frames * P);
    leg.points.forEach((k, i) => {
      const speed = pointSpeeds(points, frames, K, k, fps);
      let state = false;
      for (let t = 0; t < frames; t++) {
        const h = points[(t * K + k) * 3 + up] - leg.floors[i];
        state = (h <= ENTER_HEIGHT * c && speed[t] <= ENTER_SPEED * c) || (state && h <= EXIT_HEIGHT * c);
        on[t * P + i] = state ? 1 : 0;
      }
    });
    return on;
  });
}

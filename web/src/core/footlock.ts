/**
 * Foot locking: planted feet held still within a leash, the legs bent by IK to reach them. A port of
 * trainer/motion/footlock.py with the same steps and numbers (shared/FOOTLOCK.md): planted
 * frames per foot point (contacts.ts), one hold offset per foot with a leash and blends in and out,
 * FABRIK on the leg with its bend kept (ik.ts), the foot keeping its global rotation. The root
 * and every joint off the legs keep their rotations exactly. Computed once per motion.
 */
import { findFeet, plantedFrames, restPositions } from './contacts';
import type { Feet, Leg } from './contacts';
import type { LocalPose } from './features';
import { groundAxes } from './features';
import { endSitesFrame, fk } from './fk';
import { IK_TOLERANCE, acrossUnit, chainAxis, chainRotations, fabrik, innerSum, keepBend, norm3 } from './ik';
import type { Skeleton } from './manifest';
import { matmul3, roundHalfEven } from './rotations';

export const BLEND_SECONDS = 0.1;
export const STRAIGHT = 1e-3;
export const LEASH = 0.5;

/** What footLock did: applied false = the motion is unchanged and message says why (one line). */
export interface LockReport {
  applied: boolean;
  message: string;
  legs: number;
  /** Share of (leg, frame) pairs with a non-zero hold weight. */
  planted: number;
  /** Largest distance from a foot joint to its target after the solve, file units. */
  reach_error: number;
}

/** B, the frames of the blend out at `fps`. */
export function blendFrames(fps: number): number {
  return Math.max(1, roundHalfEven(BLEND_SECONDS * fps));
}

/** The contacts of a foot's points (footlock.py contacts): [first frame, end frame (exclusive), point] per run of planted frames (F, P), by first frame then point. */
export function contactRuns(planted: ArrayLike<number>, frames: number, P: number): [number, number, number][] {
  const out: [number, number, number][] = [];
  for (let i = 0; i < P; i++) {
    let t = 0;
    while (t < frames) {
      if (!planted[t * P + i]) { t++; continue; }
      const a = t;
      while (t < frames && planted[t * P + i]) t++;
      out.push([a, t, i]);
    }
  }
  return out.sort((x, y) => x[0] - y[0] || x[2] - y[2]);
}

/** A target for each of the n positions q (n, 3), last to first when `reverse`: `start` held while within `leash`, else dragged along to that distance (footlock.py leash_pass). */
function leashPass(q: Float64Array, n: number, start: ArrayLike<number>, leash: number, reverse: boolean): Float64Array {
  const out = new Float64Array(n * 3);
  let T0 = start[0], T1 = start[1], T2 = start[2];
  for (let k = 0; k < n; k++) {
    const t = reverse ? n - 1 - k : k, o = t * 3;
    const d0 = T0 - q[o], d1 = T1 - q[o + 1], d2 = T2 - q[o + 2], far = norm3(d0, d1, d2);
    if (far > leash) { T0 = q[o] + d0 * (leash / far); T1 = q[o + 1] + d1 * (leash / far); T2 = q[o + 2] + d2 * (leash / far); }
    out[o] = T0; out[o + 1] = T1; out[o + 2] = T2;
  }
  return out;
}

/** The held target over one contact (footlock.py contact_path): the forward leash pass from `start` or the backward one from its last target, whichever stays closer to q on average (a tie: forward). */
export function contactPath(q: Float64Array, n: number, start: ArrayLike<number>, leash: number): Float64Array {
  const fwd = leashPass(q, n, start, leash, false);
  const back = leashPass(q, n, fwd.subarray((n - 1) * 3, n * 3), leash, true);
  const near = (path: Float64Array) => {
    let sum = 0;
    for (let t = 0; t < n; t++) sum += norm3(path[t * 3] - q[t * 3], path[t * 3 + 1] - q[t * 3 + 1], path[t * 3 + 2] - q[t * 3 + 2]);
    return sum / n;
  };
  return near(back) < near(fwd) ? back : fwd;
}

/**
 * The foot's offset (F, 3) and largest point weight (F) from its points' positions p (F, P, 3)
 * before locking, their planted flags (F, P), the blend length and the leash in file units
 * (footlock.py hold_offsets).
 */
export function holdOffsets(p: ArrayLike<number>, planted: ArrayLike<number>, frames: number, P: number, blend: number,
  leash: number): { offset: Float64Array; weight: Float64Array } {
  const W = new Float64Array(frames * P), D = new Float64Array(frames * P * 3);
  for (const [s, e, i] of contactRuns(planted, frames, P)) {
    const start = [0, 0, 0];
    let ws = 0;
    for (let j = 0; j < P; j++) {
      ws += W[s * P + j];
      for (let a = 0; a < 3; a++) start[a] += W[s * P + j] * D[(s * P + j) * 3 + a];
    }
    for (let a = 0; a < 3; a++) start[a] = p[(s * P + i) * 3 + a] + start[a] / Math.max(ws, 1); // with the foot as held
    const n = e - s, q = new Float64Array(n * 3);
    for (let t = 0; t < n; t++) for (let a = 0; a < 3; a++) q[t * 3 + a] = p[((s + t) * P + i) * 3 + a];
    const path = contactPath(q, n, start, leash);
    for (let t = Math.max(0, s - blend); t < Math.min(frames, e + blend); t++) {
      const k = t < s ? s - t : t >= e ? t - e + 1 : 0, wt = 1 - k / (blend + 1);
      if (!(wt > W[t * P + i])) continue;
      const r = Math.min(Math.max(t - s, 0), n - 1), o = (t * P + i) * 3;
      const d0 = path[r * 3] - p[o], d1 = path[r * 3 + 1] - p[o + 1], d2 = path[r * 3 + 2] - p[o + 2], far = norm3(d0, d1, d2);
      W[t * P + i] = wt;
      D[o] = far > leash ? d0 * (leash / far) : d0; // blending: within the leash too
      D[o + 1] = far > leash ? d1 * (leash / far) : d1;
      D[o + 2] = far > leash ? d2 * (leash / far) : d2;
    }
  }
  const offset = new Float64Array(frames * 3), weight = new Float64Array(frames);
  for (let t = 0; t < frames; t++) {
    let sw = 0, m = 0;
    for (let i = 0; i < P; i++) {
      const w = W[t * P + i];
      sw += w; m = Math.max(m, w);
      for (let a = 0; a < 3; a++) offset[t * 3 + a] += w * D[(t * P + i) * 3 + a];
    }
    for (let a = 0; a < 3; a++) offset[t * 3 + a] /= Math.max(sw, 1);
    weight[t] = m;
  }
  return { offset, weight };
}

/** The rest pose's bend of a leg: the sum of its inner joints' rest offsets from its top (file axes, the top's parent's frame). */
export function restBend(skel: Skeleton, leg: Leg): number[] {
  const r = restPositions(skel), n = leg.chain.length, rb = [0, 0, 0];
  for (let k = 1; k < n - 1; k++) for (let i = 0; i < 3; i++) rb[i] += r[leg.chain[k] * 3 + i] - r[leg.chain[0] * 3 + i];
  return rb;
}

const AXIS = new Float64Array(3), TURNED = new Float64Array(3), ACROSS = new Float64Array(3);

/** G (the 3x3 row-major block at G[g..g+9)) times v (3), into out. */
function turn(G: ArrayLike<number>, g: number, v: ArrayLike<number>, out: Float64Array): Float64Array {
  for (let i = 0; i < 3; i++) out[i] = G[g + i * 3] * v[0] + G[g + i * 3 + 1] * v[1] + G[g + i * 3 + 2] * v[2];
  return out;
}

/**
 * The way the leg Q (n, 3) bends before the solve (3, file units), across its line, into out
 * (footlock.py bend_reference); rb: restBend(); G: the top's parent's global rotation (3x3, at
 * G[gOffset..gOffset+9)).
 */
export function bendReference(rb: ArrayLike<number>, Q: ArrayLike<number>, G: ArrayLike<number>, up: 1 | 2,
  out: Float64Array = new Float64Array(3), gOffset = 0): Float64Array {
  const u = AXIS, reach = chainAxis(Q, u);
  acrossUnit(innerSum(Q, out), u, out);
  if (norm3(out[0], out[1], out[2]) > STRAIGHT * reach) return out;
  acrossUnit(turn(G, gOffset, rb, TURNED), u, out);
  if (norm3(out[0], out[1], out[2]) > STRAIGHT * reach) return out;
  acrossUnit(turn(G, gOffset, groundAxes(up).forward, TURNED), u, out);
  return out;
}

/** Q's inner joints moved by STRAIGHT x its reach along `bend` (3) when it is straight (footlock.py pre_bend, for a frame that needs a solve). */
export function preBend(Q: Float64Array, bend: ArrayLike<number>): void {
  const u = AXIS, reach = chainAxis(Q, u);
  const across = acrossUnit(innerSum(Q, ACROSS), u, ACROSS);
  const nb = norm3(bend[0], bend[1], bend[2]);
  if (!(norm3(across[0], across[1], across[2]) <= STRAIGHT * reach && nb > 1e-12)) return;
  const n = Q.length / 3, s = STRAIGHT * reach / nb, s0 = s * bend[0], s1 = s * bend[1], s2 = s * bend[2];
  for (let k = 1; k < n - 1; k++) { Q[k * 3] += s0; Q[k * 3 + 1] += s1; Q[k * 3 + 2] += s2; }
}

const IDENTITY = new Float64Array([1, 0, 0, 0, 1, 0, 0, 0, 1]);

function allFinite(a: Float64Array): boolean {
  for (let i = 0; i < a.length; i++) if (!Number.isFinite(a[i])) return false;
  return true;
}

type PoseBuffers = { points: Float64Array; pos: Float64Array; glob: Float64Array };

/**
 * Joints then End Sites (F, J + E, 3) of a pose, with the global positions (F, J, 3) and rotations
 * (F, J, 3, 3). into: buffers at least that large to write them into (their leading elements),
 * else new ones of exactly that size.
 */
export function posePoints(skel: Skeleton, pose: LocalPose, into?: PoseBuffers): PoseBuffers {
  const F = pose.frames, J = pose.joints, E = skel.end_sites.length, K = J + E;
  const { pos, glob } = fk(skel.parents, pose, into?.pos, into?.glob);
  const points = into?.points ?? new Float64Array(F * K * 3);
  for (let t = 0; t < F; t++) {
    points.set(pos.subarray(t * J * 3, (t + 1) * J * 3), t * K * 3);
    endSitesFrame(skel.end_sites, pos, glob, points, t * J * 3, t * J * 9, (t * K + J) * 3);
  }
  return { points, pos, glob };
}

/** lockPose's FK buffers, kept from one motion to the next (the crowd locks hundreds), grown as needed. */
let work: PoseBuffers = { points: new Float64Array(0), pos: new Float64Array(0), glob: new Float64Array(0) };

function workBuffers(skel: Skeleton, pose: LocalPose): PoseBuffers {
  const F = pose.frames, J = pose.joints, K = J + skel.end_sites.length;
  if (work.points.length < F * K * 3 || work.pos.length < F * J * 3 || work.glob.length < F * J * 9) {
    const grow = (a: Float64Array, n: number) => (a.length < n ? new Float64Array(n) : a);
    work = { points: grow(work.points, F * K * 3), pos: grow(work.pos, F * J * 3), glob: grow(work.glob, F * J * 9) };
  }
  return work;
}

/**
 * Bends one leg on every frame where its foot holds (weight > 0) so that its foot joint reaches
 * its position plus `offset` (F, 3), file units; writes the chain's new local rotations into rots
 * (F, J, 3, 3) where the solve is finite (footlock.py lock_pose, the loop over frames). pos (F, J, 3)
 * and glob (F, J, 3, 3): the pose's FK. Returns the largest distance left from the foot joint to its
 * target, file units. Allocates per leg, not per frame.
 */
function lockLeg(skel: Skeleton, leg: Leg, up: 1 | 2, pose: LocalPose, pos: Float64Array, glob: Float64Array,
  offset: Float64Array, weight: Float64Array, rots: Float64Array): number {
  const F = pose.frames, J = pose.joints, R = pose.rots, T = pose.trans, ch = leg.chain, n = ch.length;
  // reused every frame: the chain's positions Q (n, 3), segment lengths L (n - 1), local rotations
  // (n, 3, 3), its joints' children's translations (n - 1, 3), the solve's rotations (n, 3, 3)
  const Q = new Float64Array(n * 3), L = new Float64Array(n - 1), local = new Float64Array(n * 9);
  const childT = new Float64Array((n - 1) * 3), out = new Float64Array(n * 9), target = new Float64Array(3);
  const topParent = skel.parents[ch[0]], rb = restBend(skel, leg), bend = new Float64Array(3);
  const G = topParent >= 0 ? glob : IDENTITY, f = ch[n - 1], e = (n - 1) * 3;
  const consecutive = ch.every((j, k) => j === ch[0] + k); // the local rotations read in place (BVH order)
  let reach = 0, fresh = true;
  for (let t = 0; t < F; t++) {
    if (!(weight[t] > 0)) continue;
    const gOff = topParent >= 0 ? (t * J + topParent) * 9 : 0;
    for (let k = 0; k < n; k++) {
      const j = ch[k], pj = (t * J + j) * 3, rj = (t * J + j) * 9;
      Q[k * 3] = pos[pj]; Q[k * 3 + 1] = pos[pj + 1]; Q[k * 3 + 2] = pos[pj + 2];
      if (!consecutive) for (let a = 0; a < 9; a++) local[k * 9 + a] = R[rj + a];
      if (k > 0) { // the segment above joint k: its length computed again only where its translation changed
        const c = (k - 1) * 3, x = T[pj], y = T[pj + 1], z = T[pj + 2];
        if (fresh || x !== childT[c] || y !== childT[c + 1] || z !== childT[c + 2]) L[k - 1] = norm3(x, y, z);
        childT[c] = x; childT[c + 1] = y; childT[c + 2] = z;
      }
    }
    fresh = false;
    for (let a = 0; a < 3; a++) target[a] = Q[e + a] + offset[t * 3 + a];
    bendReference(rb, Q, G, up, bend, gOff);
    let total = 0;
    for (let k = 0; k < n - 1; k++) total += L[k];
    if (norm3(target[0] - Q[e], target[1] - Q[e + 1], target[2] - Q[e + 2]) > IK_TOLERANCE * total) preBend(Q, bend);
    fabrik(Q, L, target);
    keepBend(Q, bend);
    if (consecutive) chainRotations(G, R, childT, glob, Q, out, gOff, (t * J + f) * 9, (t * J + ch[0]) * 9);
    else chainRotations(G, local, childT, glob, Q, out, gOff, (t * J + f) * 9);
    if (!allFinite(out) || !allFinite(Q)) continue;
    for (let k = 0; k < n; k++) for (let a = 0, r = (t * J + ch[k]) * 9; a < 9; a++) rots[r + a] = out[k * 9 + a];
    reach = Math.max(reach, norm3(Q[e] - target[0], Q[e + 1] - target[1], Q[e + 2] - target[2]));
  }
  return reach;
}

/** Local rotations (F, J, 3, 3) with the feet locked (footlock.py lock_pose); leash in units of c. */
export function lockPose(skel: Skeleton, pose: LocalPose, feet: Feet, fps: number, leash = LEASH): { rots: Float64Array; report: LockReport } {
  const F = pose.frames, K = pose.joints + skel.end_sites.length;
  const { points, pos, glob } = posePoints(skel, pose, workBuffers(skel, pose));
  const rots = new Float64Array(pose.rots);
  const blend = blendFrames(fps), masks = plantedFrames(points, F, K, feet, fps);
  let held = 0, reach = 0;
  feet.legs.forEach((leg, li) => {
    const P = leg.points.length, p = new Float64Array(F * P * 3);
    for (let t = 0; t < F; t++) {
      for (let i = 0; i < P; i++) for (let a = 0; a < 3; a++) p[(t * P + i) * 3 + a] = points[(t * K + leg.points[i]) * 3 + a];
    }
    const { offset, weight } = holdOffsets(p, masks[li], F, P, blend, leash * feet.threshold);
    for (let t = 0; t < F; t++) offset[t * 3 + feet.up_axis] = Math.max(offset[t * 3 + feet.up_axis], 0); // never down
    for (let t = 0; t < F; t++) if (weight[t] > 0) held++;
    reach = Math.max(reach, lockLeg(skel, leg, feet.up_axis, pose, pos, glob, offset, weight, rots));
  });
  const legs = feet.legs.length, share = held / Math.max(F * legs, 1);
  if (held === 0) return { rots, report: { applied: false, message: 'foot locking does not apply: no foot is ever planted', legs, planted: 0, reach_error: 0 } };
  return { rots, report: { applied: true, message: `foot locking: ${legs} feet, planted on ${Math.round(100 * share)}% of their frames`, legs, planted: share, reach_error: reach } };
}

/**
 * The pose with its planted feet locked, and the report (footlock.py foot_lock). reference: the
 * training clip's pose (same skeleton) whose heights find the feet; default the pose itself.
 * up: the manifest's features.up_axis (1 Y-up, 2 Z-up). No feet, nothing planted: the same pose back.
 */
export function footLock(skel: Skeleton, pose: LocalPose, frameTime: number, up: 1 | 2, reference?: LocalPose,
  leash = LEASH): { pose: LocalPose; report: LockReport } {
  return lockWithFeet(skel, pose, frameTime, feetOf(skel, reference ?? pose, frameTime, up), leash);
}

/** The feet of a reference pose, or the one-line reason foot locking does not apply (no feet). */
export function feetOf(skel: Skeleton, reference: LocalPose, frameTime: number, up: 1 | 2): Feet | string {
  if (up !== 1 && up !== 2) throw new Error(`up must be 1 (Y) or 2 (Z), not ${up}`);
  const feet = findFeet(skel, posePoints(skel, reference).points, reference.frames, up, 1 / frameTime);
  return typeof feet === 'string' ? `foot locking does not apply: ${feet}` : feet;
}

/** footLock with the feet (or the reason) found already. */
export function lockWithFeet(skel: Skeleton, pose: LocalPose, frameTime: number, feet: Feet | string,
  leash = LEASH): { pose: LocalPose; report: LockReport } {
  if (typeof feet === 'string') return { pose, report: { applied: false, message: feet, legs: 0, planted: 0, reach_error: 0 } };
  if (feet.legs.some((l) => l.chain.some((j) => j >= pose.joints))) throw new Error(`the feet are of a larger skeleton than the motion's ${pose.joints} joints`);
  const { rots, report } = lockPose(skel, pose, feet, 1 / frameTime, leash);
  if (!report.applied) return { pose, report };
  return { pose: { ...pose, rots }, report };
}

/**
 * Locks each motion of one model once (the pages' "Lock feet"): against the training clip's pose
 * when there is one, else each motion itself. Keyed by the motion's rotation array, so copies of
 * a pose share one lock, and a locked pose given again comes back as it is.
 */
export class FootLocker {
  private done = new WeakMap<Float64Array, { rots: Float64Array; report: LockReport }>();
  /** The feet of the reference, found once (each motion's own without a reference). */
  private feet: Feet | string | null = null;

  constructor(private readonly skel: Skeleton, private readonly frameTime: number, private readonly up: 1 | 2,
    private readonly reference?: LocalPose) {}

  lock<P extends LocalPose>(pose: P): { pose: P; report: LockReport } {
    let r = this.done.get(pose.rots);
    if (!r) {
      const feet = this.referenceFeet() ?? feetOf(this.skel, pose, this.frameTime, this.up);
      const out = lockWithFeet(this.skel, pose, this.frameTime, feet);
      this.adopt(pose, out.pose.rots, out.report);
      r = this.done.get(pose.rots)!;
    }
    return { pose: r.rots === pose.rots ? pose : { ...pose, rots: r.rots }, report: r.report };
  }

  /** The reference's feet (or why there are none), found once; null without a reference (each motion's own are used). */
  referenceFeet(): Feet | string | null {
    if (this.reference && this.feet === null) this.feet = feetOf(this.skel, this.reference, this.frameTime, this.up);
    return this.feet;
  }

  /** Takes the lock of `pose` computed elsewhere (a worker's lockWithFeet with referenceFeet()): lock(pose) then returns it. */
  adopt(pose: LocalPose, rots: Float64Array, report: LockReport): void {
    const r = { rots, report };
    this.done.set(pose.rots, r);
    if (rots !== pose.rots) this.done.set(rots, r);
  }
}

/** One line for a page's info line: what "Lock feet" holds in the motions, or (once) why it does not apply. */
export function lockSummary(reports: LockReport[]): string {
  const done = reports.filter((r) => r.applied);
  if (!reports.length) return '';
  if (!done.length) return `Lock feet does not apply: ${reports[0].message.replace(/^foot locking does not apply: /, '')}.`;
  const share = done.reduce((s, r) => s + r.planted, 0) / done.length;
  return `Lock feet: ${done[0].legs} feet, planted on ${Math.round(100 * share)}% of their frames ` +
    `(${done.length} of ${reports.length} motion${reports.length > 1 ? 's' : ''}).`;
}

/**
 * Per-frame posing of crowd agents: the world positions of an agent's P points (J joints, then
 * E End Sites) at time t, by FK of the two frames around t (core fkFrame / endSitesFrame into
 * buffers allocated once) and a linear blend between them. Nothing is allocated per call.
 *
 * Time: an agent's clock starts at its t0 (when it appeared). A looped agent plays frames
 * 0..L-1 and flows from L-1 into the next cycle's frame 0; with `carry` its root keeps its travel
 * (repetition k is moved by the cycle transform G^k, see loop.ts), else it plays in place. An
 * agent that does not loop plays frames 0..L-1 and starts over at its placement.
 */
import { cyclePower, endSitesFrame, fkFrame, groundIndices } from '../core/index';
import type { Cycle, LocalPose, Placement, Skeleton } from '../core/index';

export interface PosedAgent {
  pose: LocalPose;
  cycle: Cycle | null;
  placement: Placement;
  /** Seconds of playback time at which this agent's clock reads 0. */
  t0: number;
}

export class Poser {
  readonly joints: number;
  readonly points: number;
  private posA: Float64Array;
  private rotA: Float64Array;
  private posB: Float64Array;
  private rotB: Float64Array;
  private endA: Float64Array;
  private endB: Float64Array;
  private g = new Float64Array(4);
  private ia: number;
  private ib: number;
  private up: number;
  /** The last pose() call's two blended frames f0 and f1 of the agent's motion and f1's weight w
   *  (f1 is f0 + 1, or 0 of the next cycle, or f0 at the end of a motion that does not loop), and
   *  their rigid ground transforms (cos, sin, ta, tb): placement o G^k of each frame's cycle. */
  readonly last = { f0: 0, f1: 0, w: 0 };
  readonly tA = new Float64Array(4);
  readonly tB = new Float64Array(4);

  constructor(private parents: number[], private endSites: Skeleton['end_sites'], up: 1 | 2, private frameTime: number, public carry = true) {
    const J = parents.length, E = endSites.length;
    this.joints = J;
    this.points = J + E;
    this.posA = new Float64Array(J * 3);
    this.rotA = new Float64Array(J * 9);
    this.posB = new Float64Array(J * 3);
    this.rotB = new Float64Array(J * 9);
    this.endA = new Float64Array(E * 3);
    this.endB = new Float64Array(E * 3);
    [this.ia, this.ib] = groundIndices(up);
    this.up = up;
  }

  /** placement o G^k as (cos, sin, ta, tb) into out. */
  private transform(agent: PosedAgent, k: number, out: Float64Array): void {
    const p = agent.placement, ch = Math.cos(p.heading), sh = Math.sin(p.heading);
    if (k === 0 || !agent.cycle) {
      out[0] = ch; out[1] = sh; out[2] = p.a; out[3] = p.b;
      return;
    }
    const g = cyclePower(agent.cycle, k, this.g);
    out[0] = ch * g[0] - sh * g[1];
    out[1] = sh * g[0] + ch * g[1];
    out[2] = ch * g[2] - sh * g[3] + p.a;
    out[3] = sh * g[2] + ch * g[3] + p.b;
  }

  /**
   * World positions (P, 3), file units, of `agent` at playback time t, written to out at offset.
   * Returns the (fractional) frame shown.
   */
  pose(agent: PosedAgent, t: number, out: Float32Array | Float64Array, offset = 0): number {
    const L = agent.pose.frames, ft = this.frameTime;
    const tau = Math.max(0, t - agent.t0);
    let f0: number, f1: number, w: number, k0 = 0, k1 = 0;
    if (agent.cycle) {
      const u = tau / ft, k = Math.floor(u / L), v = u - k * L;
      f0 = Math.min(L - 1, Math.floor(v));
      w = v - f0;
      f1 = f0 + 1;
      k0 = k1 = this.carry ? k : 0;
      if (f1 === L) {
        f1 = 0;
        if (this.carry) k1 = k + 1;
      }
    } else {
      const span = L - 1, v = span > 0 ? (tau / ft) % span : 0;
      f0 = Math.floor(v);
      w = v - f0;
      f1 = Math.min(f0 + 1, L - 1);
    }
    const J = this.joints, E = this.points - J;
    fkFrame(this.parents, agent.pose, f0, this.posA, this.rotA);
    fkFrame(this.parents, agent.pose, f1, this.posB, this.rotB);
    if (E) {
      endSitesFrame(this.endSites, this.posA, this.rotA, this.endA);
      endSitesFrame(this.endSites, this.posB, this.rotB, this.endB);
    }
    this.transform(agent, k0, this.tA);
    this.transform(agent, k1, this.tB);
    this.last.f0 = f0; this.last.f1 = f1; this.last.w = w;
    const ia = this.ia, ib = this.ib, iu = this.up, tA = this.tA, tB = this.tB;
    for (let n = 0; n < this.points; n++) {
      const A = n < J ? this.posA : this.endA, B = n < J ? this.posB : this.endB, q = (n < J ? n : n - J) * 3;
      const aA = A[q + ia], bA = A[q + ib], aB = B[q + ia], bB = B[q + ib];
      const o = offset + n * 3;
      out[o + ia] = (1 - w) * (tA[0] * aA - tA[1] * bA + tA[2]) + w * (tB[0] * aB - tB[1] * bB + tB[2]);
      out[o + ib] = (1 - w) * (tA[1] * aA + tA[0] * bA + tA[3]) + w * (tB[1] * aB + tB[0] * bB + tB[3]);
      out[o + iu] = (1 - w) * A[q + iu] + w * B[q + iu];
    }
    return f0 + w;
  }
}

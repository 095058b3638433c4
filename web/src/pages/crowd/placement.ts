/**
 * Where the agents of a crowd stand: seeded dart throwing (Poisson-disk style) of footprint
 * circles on the ground plane, so no two agents overlap over their whole first play.
 *
 * Ground coordinates (a, b) and placements are core's (web/src/core/ground.ts). File units
 * throughout.
 *
 * An agent's footprint is the smallest-box circle around its root's track on the ground (its
 * decoded motion, started at the origin with yaw 0) widened by the skeleton's body radius, so
 * a walker reserves the strip it walks along and a dancer only its own spot. Agents are placed
 * one at a time in index order: candidate k of agent i is drawn from the counter-based stream
 * uniform(sampleSeed(seed, i) + salt, 3k .. 3k+2) (position in a disc, heading), so a seed gives
 * the same crowd, and the disc grows by `growth` whenever `attempts` candidates in a row fail.
 */
import { groundIndices, mix32, sampleSeed, uniform, type Placement } from '../../core/index';

/** A circle in the agent's own ground frame (before its placement). */
export interface Footprint {
  /** Centre, ground coordinates (a, b), file units. */
  ca: number;
  cb: number;
  radius: number;
}

/**
 * Footprint of a root track: `track` holds (F, 2) ground coordinates (a, b) of the root per
 * frame; the circle around their bounding box's centre, widened by bodyRadius.
 */
export function footprintOfTrack(track: ArrayLike<number>, bodyRadius: number): Footprint {
  const F = track.length / 2;
  if (!(F >= 1 && Number.isInteger(F))) throw new Error(`footprint: the track has ${track.length} values, expected (F, 2) with F >= 1`);
  let loA = Infinity, hiA = -Infinity, loB = Infinity, hiB = -Infinity;
  for (let f = 0; f < F; f++) {
    const a = track[2 * f], b = track[2 * f + 1];
    if (a < loA) loA = a;
    if (a > hiA) hiA = a;
    if (b < loB) loB = b;
    if (b > hiB) hiB = b;
  }
  const ca = (loA + hiA) / 2, cb = (loB + hiB) / 2;
  let r2 = 0;
  for (let f = 0; f < F; f++) r2 = Math.max(r2, (track[2 * f] - ca) ** 2 + (track[2 * f + 1] - cb) ** 2);
  return { ca, cb, radius: Math.sqrt(r2) + bodyRadius };
}

/** (F, 2) ground track of the root (joint 0) of local translations (F, J, 3). */
export function rootTrack(trans: ArrayLike<number>, frames: number, joints: number, up: 1 | 2): Float64Array {
  const [ia, ib] = groundIndices(up);
  const out = new Float64Array(frames * 2);
  for (let f = 0; f < frames; f++) {
    out[2 * f] = trans[f * joints * 3 + ia];
    out[2 * f + 1] = trans[f * joints * 3 + ib];
  }
  return out;
}

/** The footprint's centre in world ground coordinates once placed. */
export function placedCentre(fp: Footprint, p: Placement): [number, number] {
  const c = Math.cos(p.heading), s = Math.sin(p.heading);
  return [p.a + c * fp.ca - s * fp.cb, p.b + s * fp.ca + c * fp.cb];
}

export interface PlacerOptions {
  /** Candidates per disc size before the disc grows (default 40). */
  attempts?: number;
  /** Disc radius factor after `attempts` failures in a row (default 1.15). */
  growth?: number;
  /** Share of the disc the footprints are meant to cover (default 0.3); sets the first disc. */
  density?: number;
}

/**
 * Incremental, seeded placement of up to `count` agents. place(i, fp) finds agent i a spot that
 * overlaps no other placed agent; remove(i) frees its spot (before a regeneration re-places it).
 */
export class Placer {
  readonly placements: (Placement | null)[];
  readonly footprints: (Footprint | null)[];
  /** Current disc radius around the origin that candidates are drawn from (0 until the first place()). */
  discRadius = 0;
  private centres: Float64Array;
  private readonly attempts: number;
  private readonly growth: number;
  private readonly density: number;

  constructor(readonly seed: number, readonly count: number, opts: PlacerOptions = {}) {
    if (!(Number.isInteger(count) && count >= 1)) throw new Error(`placement: count is ${count}, expected a whole number >= 1`);
    this.attempts = opts.attempts ?? 40;
    this.growth = opts.growth ?? 1.15;
    this.density = opts.density ?? 0.3;
    this.placements = new Array(count).fill(null);
    this.footprints = new Array(count).fill(null);
    this.centres = new Float64Array(count * 2);
  }

  /** Whether footprint fp placed at p overlaps any placed agent other than `self`. */
  overlaps(fp: Footprint, p: Placement, self: number): boolean {
    const [x, y] = placedCentre(fp, p);
    for (let j = 0; j < this.count; j++) {
      const q = this.footprints[j];
      if (j === self || !q || !this.placements[j]) continue;
      const dx = x - this.centres[2 * j], dy = y - this.centres[2 * j + 1], r = fp.radius + q.radius;
      if (dx * dx + dy * dy < r * r) return true;
    }
    return false;
  }

  /**
   * Place agent i (replacing its old spot, if any). `prefer`: try this placement first (e.g. the
   * agent's old spot after a regeneration). `salt` picks another candidate stream for the same i.
   * `aim`: the heading of a candidate whose footprint centre lands at (a, b) (a herd going one way
   * or toward a target), instead of a seeded one.
   */
  place(i: number, fp: Footprint, prefer?: Placement, salt = 0, aim?: (a: number, b: number) => number): Placement {
    if (!(Number.isInteger(i) && i >= 0 && i < this.count)) throw new Error(`placement: agent ${i} is outside 0..${this.count - 1}`);
    if (!(fp.radius > 0 && Number.isFinite(fp.radius))) throw new Error(`placement: agent ${i} has footprint radius ${fp.radius}, expected a positive number`);
    this.remove(i);
    if (this.discRadius === 0) this.discRadius = fp.radius * Math.sqrt(this.count / this.density);
    let chosen: Placement | null = prefer && !this.overlaps(fp, prefer, i) ? prefer : null;
    const stream = mix32((sampleSeed(this.seed >>> 0, i) + salt) >>> 0);
    for (let k = 0; !chosen; k++) {
      if (k > 0 && k % this.attempts === 0) this.discRadius *= this.growth;
      const r = this.discRadius * Math.sqrt(uniform(stream, 3 * k)), phi = 2 * Math.PI * uniform(stream, 3 * k + 1);
      const heading = aim ? aim(r * Math.cos(phi), r * Math.sin(phi)) : 2 * Math.PI * uniform(stream, 3 * k + 2);
      // The footprint's centre lands in the disc; the agent's origin follows from it.
      const c = Math.cos(heading), s = Math.sin(heading);
      const cand = { a: r * Math.cos(phi) - (c * fp.ca - s * fp.cb), b: r * Math.sin(phi) - (s * fp.ca + c * fp.cb), heading };
      if (!this.overlaps(fp, cand, i)) chosen = cand;
    }
    const [x, y] = placedCentre(fp, chosen);
    this.centres[2 * i] = x;
    this.centres[2 * i + 1] = y;
    this.placements[i] = chosen;
    this.footprints[i] = fp;
    return chosen;
  }

  remove(i: number): void {
    this.placements[i] = null;
    this.footprints[i] = null;
  }
}

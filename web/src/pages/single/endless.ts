/**
 * Endless playback: the variations keep growing while they play. Each chunk is one inpainting
 * request (core/inpaint.ts): its first CONTEXT_SECONDS are the last frames of every variation,
 * fixed, and the CHUNK_SECONDS after them are generated, so the new frames join the old ones
 * with no seam (the fixed frames are the old ones exactly, velocities included, the chunk's
 * smoothing is undone on them and its first generated frames are blended onto their continuation,
 * core/joins.ts); the chunk's generated frames are appended to the features, which
 * decode to one continuous motion. A chunk is asked for whenever less than AHEAD_SECONDS are left
 * before the playhead reaches the end.
 */
import { keep_mask } from '../../core/index';
import type { Known, Manifest } from '../../core/index';

export const CONTEXT_SECONDS = 1;
export const CHUNK_SECONDS = 4;
export const AHEAD_SECONDS = 6;
/** Endless playback stops at this length of motion, seconds (the Length field's largest). */
export const MAX_SECONDS = 600;

/** Context frames K and new frames N of a chunk for motions of L frames. */
export function chunkFrames(m: Pick<Manifest, 'frame_time' | 'model'>, L: number): { K: number; N: number } {
  const K = Math.max(1, Math.min(L, Math.round(CONTEXT_SECONDS / m.frame_time)));
  return { K, N: Math.max(Math.round(CHUNK_SECONDS / m.frame_time), m.model.min_frames - K, 1) };
}

/** The chunk's request (B, C, K + N): motion b's last K frames (normalized (C, L) each) fixed at the start. */
export function chunkRequest(m: Pick<Manifest, 'features' | 'frame_time' | 'model'>, motions: Float32Array[], L: number): Known {
  const { K, N } = chunkFrames(m, L), ft = m.frame_time;
  const one = motions.map((z) => keep_mask(m, z, [{ src_start: (L - K) * ft, src_end: (L - 1) * ft, out_start: 0 }], K + N));
  const n = one[0].mask.length, all: Known = { x_known: new Float32Array(one.length * n), mask: new Float32Array(one.length * n) };
  one.forEach((k, b) => { all.x_known.set(k.x_known, b * n); all.mask.set(k.mask, b * n); });
  return all;
}

/** Motion z (C, L) with the chunk's frames after its K context frames appended: (C, L + N). */
export function appendChunk(C: number, z: Float32Array, L: number, chunk: Float32Array, K: number): Float32Array {
  const F = chunk.length / C, N = F - K, out = new Float32Array(C * (L + N));
  for (let c = 0; c < C; c++) {
    out.set(z.subarray(c * L, (c + 1) * L), c * (L + N));
    out.set(chunk.subarray(c * F + K, (c + 1) * F), c * (L + N) + L);
  }
  return out;
}

/** What endless playback needs from the page. */
export interface EndlessHost {
  manifest(): Manifest | null;
  /** The variations' normalized features (C, frames) each, one length; empty: nothing to extend. */
  motions(): { features: Float32Array; frames: number }[];
  /** Sample `frames` frames for every motion with `known` (B, C, frames), chunk number `chunk`
   *  (1, 2, ...: its seed); each motion's features (C, frames), or null when the page moved on
   *  (new variations, cancelled) and the chunk is to be dropped. */
  generate(known: Known, frames: number, chunk: number): Promise<Float32Array[] | null>;
  /** The motions grew to `frames` frames: their features. */
  grow(features: Float32Array[], frames: number): void;
  /** Seconds of motion left between the playhead and the end. */
  ahead(): number;
  /** Endless playback stopped by itself: why (one line); `failed`: a chunk failed (the page shows it as an error). */
  stopped(why: string, failed: boolean): void;
}

const sleep = (ms: number) => new Promise((r) => setTimeout(r, ms));

export class Endless {
  private token = 0;
  private running = false;
  chunks = 0;

  constructor(private host: EndlessHost) {}

  get on(): boolean {
    return this.running;
  }

  start(): void {
    if (this.running) return;
    this.running = true;
    void this.loop(++this.token);
  }

  stop(): void {
    this.running = false;
    this.token++;
  }

  private halt(why: string, failed = false): void {
    this.stop();
    this.host.stopped(why, failed);
  }

  private async loop(my: number): Promise<void> {
    while (this.token === my) {
      const m = this.host.manifest(), motions = this.host.motions();
      if (!m || !motions.length) return this.halt('Endless playback: generate a variation first, then tick Endless playback');
      const L = motions[0].frames;
      if (L * m.frame_time >= MAX_SECONDS) return this.halt(`Endless playback stopped at ${MAX_SECONDS} s of motion`);
      if (this.host.ahead() > AHEAD_SECONDS) {
        await sleep(200);
        continue;
      }
      const { K, N } = chunkFrames(m, L), C = m.features.num_channels;
      let chunk: Float32Array[] | null;
      try {
        chunk = await this.host.generate(chunkRequest(m, motions.map((q) => q.features), L), K + N, ++this.chunks);
      } catch (e) {
        return this.halt(e instanceof Error ? e.message : String(e), true);
      }
      if (this.token !== my) return;
      if (!chunk) continue; // the page has other motions now: the next round extends them
      this.host.grow(motions.map((q, b) => appendChunk(C, q.features, L, chunk![b], K)), L + N);
    }
  }
}

/**
 * The crowd page's settings: the crowd form read and checked against the model (each bad field
 * one sentence), and the sampler and batch size, which the page URL may override for benchmarks.
 */
import { MAX_TAKES, SAMPLER_MODES, defaultSampler } from '../../core/index';
import type { Manifest, SamplerMode } from '../../core/index';
import { ModelFileError } from '../../runtime/models';
import { poolShape } from '../../runtime/pool';
import { $, readNumber } from '../../view/ui';
import type { CrowdSettings } from './queue';

/** Agents per network call (when their lengths agree); crowd.html?batch=N overrides it, for benchmarks. */
const MAX_BATCH = 4;

/** Agents per network call: ?batch=N in the page URL, else MAX_BATCH. */
export function batchSize(): number {
  return Math.max(1, Math.floor(Number(new URLSearchParams(location.search).get('batch'))) || MAX_BATCH);
}

/** Sampling workers and WASM threads per worker: one worker per core (runtime/pool.ts poolShape);
 *  crowd.html?workers=N&threads=M overrides either, for benchmarks. */
export function poolSize(): { workers: number; threads: number } {
  const q = new URLSearchParams(location.search), shape = poolShape(navigator.hardwareConcurrency || 1);
  const asked = (name: string) => Math.floor(Number(q.get(name)));
  return { workers: Math.min(8, asked('workers') || shape.workers), threads: Math.min(8, asked('threads') || shape.threads) };
}

/** "2 workers, 1 thread each" / "1 thread": the pool for the model line. */
export function workersText(workers: number, threads: number): string {
  const t = `${threads} thread${threads > 1 ? 's' : ''}`;
  return workers > 1 ? `${workers} workers, ${t} each` : t;
}

/** The crowd's sampler and its default steps: the model's calibrated ones, or ?sampler=NAME
 *  (benchmarks compare it with DDIM: scripts/bench-steps.mjs). */
export function crowdSampler(m: Manifest): { mode: SamplerMode; steps: number } {
  const asked = new URLSearchParams(location.search).get('sampler');
  const usable = SAMPLER_MODES.includes(asked as SamplerMode) && asked !== 'ancestral' && (asked !== 'distilled' || !!m.model.student);
  return defaultSampler(m, usable ? asked as SamplerMode : undefined);
}

/** The crowd form read against the model `m`; `clip`: the model has the training clip's features
 *  (closeness and takes need them; without, they are 0 and 1). Throws a ModelFileError listing every field that is not usable. */
export function readSettings(m: Manifest, clip: boolean): CrowdSettings {
  const problems: string[] = [];
  const get = (id: string, label: string, min: number, max: number, integer: boolean) => {
    const v = readNumber(id, label, min, max, integer);
    if (typeof v === 'string') { problems.push(v); return NaN; }
    return v;
  };
  const minLen = m.model.min_frames * m.frame_time;
  const s: CrowdSettings = {
    count: get('count', 'Agents', 1, 500, true),
    minSeconds: get('min-length', 'Shortest', minLen, 600, false),
    maxSeconds: get('max-length', 'Longest', minLen, 600, false),
    steps: get('steps', 'Steps', 1, m.diffusion.timesteps, true),
    seed: get('seed', 'Seed', 0, 2 ** 32 - 1, true),
    loop: $<HTMLInputElement>('loop').checked,
    closeness: clip ? Number($<HTMLInputElement>('closeness').value) / 100 : 0,
    takes: clip && !$<HTMLInputElement>('takes').disabled ? get('takes', 'Takes', 1, MAX_TAKES, true) : 1,
  };
  if (s.maxSeconds < s.minSeconds) problems.push(`Longest: ${s.maxSeconds} s is shorter than Shortest, ${s.minSeconds} s`);
  if (problems.length) throw new ModelFileError('Check the crowd settings', problems);
  return s;
}

/**
 * Several sampling workers behind one handle, for work that comes in independent batches (the
 * crowd's agents). Each worker is an Engine (./engine.ts) with its own ONNX Runtime session; a
 * request goes to the worker with the fewest requests pending, so `size` batches run at once.
 *
 * Why: one network call on a 300-frame motion is a chain of small matrix products that a second
 * WASM thread inside the same session barely speeds up (docs/benchmarks.md "Web (browser):
 * notes"), while two sessions on two cores each run their own batch at full speed. A batch's
 * result does not depend on which worker ran it (its seeds come with the request), so the crowd
 * is the same motion for motion whatever the pool's size.
 */
import type { LocalPose } from '../core/index';
import { Engine } from './engine';
import type { GenerateParams, GenerateTimings, NetworkFile, PoseData, RuntimeInfo } from './protocol';

type OnProgress = (done: number, total: number, elapsedMs: number) => void;

/** Workers and WASM threads each for a machine of `cores` logical cores: one worker per core,
 *  leaving one core to the page when there are more than two, at most `maxWorkers`; one thread
 *  each. `cores` < 1 (unknown) gives one worker. */
export function poolShape(cores: number, maxWorkers = 4): { workers: number; threads: number } {
  const c = Math.floor(cores) || 1;
  const workers = Math.max(1, Math.min(maxWorkers, c > 2 ? c - 1 : c));
  return { workers, threads: 1 };
}

export class EnginePool {
  private engines: Engine[];
  private pending: number[];

  /** size: number of workers (>= 1). make: builds one Engine (tests pass a fake). */
  constructor(readonly size: number, make: () => Engine = () => new Engine()) {
    if (!(size >= 1)) throw new Error(`a worker pool needs at least one worker, got ${size}`);
    this.engines = Array.from({ length: size }, make);
    this.pending = this.engines.map(() => 0);
  }

  /** Open the model in every worker (each gets its own copy of `model`, which is transferred and
   *  unusable afterwards); resolves with the first worker's RuntimeInfo, its `threads` the
   *  threads of one worker. Rejects as Engine.load does. student: as Engine.load, copied the same way. */
  async load(manifest: unknown, source: string, model: ArrayBuffer, threads: number, warmupMs = 0, modelName = 'model.onnx',
    student: NetworkFile | null = null): Promise<RuntimeInfo> {
    const last = this.engines.length - 1;
    const copies = this.engines.map((_, i) => (i === last ? model : model.slice(0)));
    const students = this.engines.map((_, i) => (student && { name: student.name, bytes: i === last ? student.bytes : student.bytes.slice(0) }));
    const infos = await Promise.all(this.engines.map((e, i) => e.load(manifest, source, copies[i], threads, warmupMs, modelName, students[i])));
    return infos[0];
  }

  /** The training clip that takes are compared with, in every worker (Engine.setReference). */
  async setReference(pose: LocalPose | null): Promise<void> {
    await Promise.all(this.engines.map((e) => e.setReference(pose)));
  }

  /** Sample one batch on the least busy worker (ties: the lowest index); as Engine.generate. */
  async generate(params: GenerateParams, onProgress?: OnProgress): Promise<{ poses: PoseData[]; timings: GenerateTimings }> {
    let k = 0;
    for (let i = 1; i < this.size; i++) if (this.pending[i] < this.pending[k]) k = i;
    this.pending[k]++;
    try {
      return await this.engines[k].generate(params, onProgress);
    } finally {
      this.pending[k]--;
    }
  }

  /** Stop every request of every worker (Engine.cancel). */
  cancel(): void {
    for (const e of this.engines) e.cancel();
  }
}

/**
 * The crowd page's handle on its sampling worker: load() and run(job) as promises, with step
 * progress and cancel(). Requests run one at a time in the worker, in the order sent. Failures
 * are EngineError (a headline and plain-language problems) or Cancelled (web/src/app/workerClient.ts).
 */
import { Cancelled, EngineError, WorkerClient } from '../app/workerClient';
import type { CrowdJob, CrowdPose, CrowdTimings, FromCrowdWorker, RuntimeInfo, ToCrowdWorker } from './protocol';

export { Cancelled, EngineError };

export class CrowdEngine {
  private client = new WorkerClient<ToCrowdWorker, FromCrowdWorker>(
    new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' }), "the crowd's sampling worker");

  /** Open model.onnx bytes with its parsed manifest; the ArrayBuffer is transferred. */
  async load(manifest: unknown, source: string, model: ArrayBuffer, threads: number): Promise<RuntimeInfo> {
    const msg = await this.client.request((id) => ({ type: 'load', id, manifest, source, model, threads }), [model]);
    if (msg.type !== 'loaded') throw new EngineError(`unexpected reply ${msg.type}`);
    return msg.info;
  }

  /** Generate one batch of agents; rejects with Cancelled after cancel(). */
  async run(job: CrowdJob, onProgress?: (done: number, total: number) => void): Promise<{ poses: CrowdPose[]; timings: CrowdTimings }> {
    const transfer = job.startX0 ? [job.startX0.buffer as ArrayBuffer] : [];
    const msg = await this.client.request((id) => ({ type: 'generate', id, job }), transfer,
      onProgress && ((m) => onProgress(m.done, m.total)));
    if (msg.type !== 'result') throw new EngineError(`unexpected reply ${msg.type}`);
    return { poses: msg.poses, timings: msg.timings };
  }

  /** Stop every request still pending (the running one within one step). */
  cancel(): void {
    for (const id of this.client.pendingIds()) this.client.post({ type: 'cancel', id });
  }
}

/**
 * The page's handle on the sampling worker: promise-returning load() and generate(), progress
 * callbacks, and cancel(). One request runs at a time; the worker answers by request id
 * (web/src/app/workerClient.ts).
 */
import type { FromWorker, GenerateParams, GenerateTimings, PoseData, RuntimeInfo, ToWorker } from './protocol';
import { Cancelled, EngineError, WorkerClient } from './workerClient';

export { Cancelled, EngineError };

type OnProgress = (done: number, total: number, elapsedMs: number) => void;

export class Engine {
  private client = new WorkerClient<ToWorker, FromWorker>(
    new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' }), 'the sampling worker',
    (msg) => (msg.type === 'cancelled' ? new Cancelled(msg.requestedAt, msg.stoppedAt, msg.total) : new Cancelled()));

  /** Open `model` (the bytes of model.onnx) with `manifest` (parsed JSON); rejects with EngineError
   *  listing every mismatch between them. The ArrayBuffer is transferred (unusable afterwards). */
  async load(manifest: unknown, source: string, model: ArrayBuffer, threads: number, warmupMs = 1500, modelName = 'model.onnx'): Promise<RuntimeInfo> {
    const msg = await this.client.request((id) => ({ type: 'load', id, manifest, source, model, modelName, threads, warmupMs }), [model]);
    if (msg.type !== 'loaded') throw new EngineError(`unexpected reply ${msg.type}`);
    return msg.info;
  }

  /** Sample `params.batch` variations; rejects with Cancelled after cancel(). */
  async generate(params: GenerateParams, onProgress?: OnProgress): Promise<{ poses: PoseData[]; timings: GenerateTimings }> {
    const msg = await this.client.request((id) => ({ type: 'generate', id, params }), [],
      onProgress && ((m) => onProgress(m.done, m.total, m.elapsedMs)));
    if (msg.type !== 'result') throw new EngineError(`unexpected reply ${msg.type}`);
    return { poses: msg.poses, timings: msg.timings };
  }

  /** Stop the running generation; the worker checks before every network call. */
  cancel(): void {
    this.client.post({ type: 'cancel', id: this.client.lastId });
  }
}

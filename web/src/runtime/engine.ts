/**
 * A page's handle on the sampling worker (./worker.ts): load() and generate() as promises, with
 * step progress and cancel(). Requests run one at a time in the worker, in the order sent.
 * Failures are EngineError (a headline and plain-language problems) or Cancelled (./client.ts).
 */
import { Cancelled, EngineError, WorkerClient } from './client';
import type { LocalPose } from '../core/index';
import type { FromWorker, GenerateParams, GenerateTimings, NetworkFile, PoseData, RuntimeInfo, ToWorker } from './protocol';

export { Cancelled, EngineError };

type OnProgress = (done: number, total: number, elapsedMs: number) => void;

export class Engine {
  private client = new WorkerClient<ToWorker, FromWorker>(
    new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' }), 'the sampling worker',
    (msg) => (msg.type === 'cancelled' ? new Cancelled(msg.requestedAt, msg.stoppedAt, msg.total) : new Cancelled()));

  /** Open `model` (the bytes of model.onnx) with `manifest` (parsed JSON); rejects with EngineError
   *  listing every mismatch between them. The ArrayBuffer is transferred (unusable afterwards).
   *  warmupMs: network calls on zeros after loading, to get WASM compiled (0 = none). student: the
   *  few-step student network (manifest model.student), transferred too. */
  async load(manifest: unknown, source: string, model: ArrayBuffer, threads: number, warmupMs = 0, modelName = 'model.onnx',
    student: NetworkFile | null = null): Promise<RuntimeInfo> {
    const transfer = student ? [model, student.bytes] : [model];
    const msg = await this.client.request((id) => ({ type: 'load', id, manifest, source, model, modelName, threads, warmupMs, ...(student ? { student } : {}) }), transfer);
    if (msg.type !== 'loaded') throw new EngineError(`unexpected reply ${msg.type}`);
    return msg.info;
  }

  /** The training clip (a pose at the manifest's frame time) that several takes are compared
   *  with (core/takes.ts), after load(); null: none, one take only. The pose is copied. */
  async setReference(pose: LocalPose | null): Promise<void> {
    const msg = await this.client.request((id) => ({ type: 'reference', id, pose }), []);
    if (msg.type !== 'done') throw new EngineError(`unexpected reply ${msg.type}`);
  }

  /** Sample `params.batch` motions; rejects with Cancelled after cancel(). params.startX0 and
   *  params.known, when given, are transferred. */
  async generate(params: GenerateParams, onProgress?: OnProgress): Promise<{ poses: PoseData[]; timings: GenerateTimings }> {
    const arrays = [params.startX0, params.known?.x_known, params.known?.mask, params.known?.x_guide, params.known?.guide].filter((a): a is Float32Array => !!a);
    const transfer = [...new Set(arrays.map((a) => a.buffer as ArrayBuffer))];
    const msg = await this.client.request((id) => ({ type: 'generate', id, params }), transfer,
      onProgress && ((m) => onProgress(m.done, m.total, m.elapsedMs)));
    if (msg.type !== 'result') throw new EngineError(`unexpected reply ${msg.type}`);
    return { poses: msg.poses, timings: msg.timings };
  }

  /** Stop every request still pending: the running one within one step, the queued ones before they start. */
  cancel(): void {
    for (const id of this.client.pendingIds()) this.client.post({ type: 'cancel', id });
  }
}

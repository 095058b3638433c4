/**
 * The page's handle on the sampling worker: promise-returning load() and generate(), progress
 * callbacks, and cancel(). One request runs at a time; the worker answers by request id.
 */
import type { FromWorker, GenerateParams, GenerateTimings, PoseData, RuntimeInfo, ToWorker } from './protocol';

/** A failure the user can act on: a headline and the list of plain-language problems. */
export class EngineError extends Error {
  constructor(message: string, readonly problems: string[] = []) {
    super(message);
  }
}

/** The generation was cancelled: `requestedAt` steps were done when the worker saw the request,
 *  `stoppedAt` when it stopped, of `total` (-1, -1, 0 when unknown). */
export class Cancelled extends Error {
  constructor(readonly requestedAt = -1, readonly stoppedAt = -1, readonly total = 0) {
    super('cancelled');
  }
}

type Pending = {
  resolve: (msg: FromWorker) => void;
  reject: (e: Error) => void;
  onProgress?: (done: number, total: number, elapsedMs: number) => void;
};

export class Engine {
  private worker: Worker;
  private nextId = 1;
  private pending = new Map<number, Pending>();
  private current = 0;

  constructor() {
    this.worker = new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' });
    this.worker.onmessage = (ev: MessageEvent<FromWorker>) => this.receive(ev.data);
    this.worker.onerror = (ev) => {
      const err = new EngineError(`the sampling worker failed: ${ev.message || 'unknown error (see the console)'}`);
      for (const p of this.pending.values()) p.reject(err);
      this.pending.clear();
    };
  }

  private receive(msg: FromWorker): void {
    const p = this.pending.get(msg.id);
    if (!p) return;
    if (msg.type === 'progress') {
      p.onProgress?.(msg.done, msg.total, msg.elapsedMs);
      return;
    }
    this.pending.delete(msg.id);
    if (msg.type === 'error') p.reject(new EngineError(msg.message, msg.problems));
    else if (msg.type === 'cancelled') p.reject(new Cancelled(msg.requestedAt, msg.stoppedAt, msg.total));
    else p.resolve(msg);
  }

  private request(make: (id: number) => ToWorker, transfer: Transferable[], onProgress?: Pending['onProgress']): Promise<FromWorker> {
    const id = this.nextId++;
    this.current = id;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject, onProgress });
      this.worker.postMessage(make(id), transfer);
    });
  }

  /** Open `model` (the bytes of model.onnx) with `manifest` (parsed JSON); rejects with EngineError
   *  listing every mismatch between them. The ArrayBuffer is transferred (unusable afterwards). */
  async load(manifest: unknown, source: string, model: ArrayBuffer, threads: number, warmupMs = 1500, modelName = 'model.onnx'): Promise<RuntimeInfo> {
    const msg = await this.request((id) => ({ type: 'load', id, manifest, source, model, modelName, threads, warmupMs }), [model]);
    if (msg.type !== 'loaded') throw new EngineError(`unexpected reply ${msg.type}`);
    return msg.info;
  }

  /** Sample `params.batch` variations; rejects with Cancelled after cancel(). */
  async generate(params: GenerateParams, onProgress?: Pending['onProgress']): Promise<{ poses: PoseData[]; timings: GenerateTimings }> {
    const msg = await this.request((id) => ({ type: 'generate', id, params }), [], onProgress);
    if (msg.type !== 'result') throw new EngineError(`unexpected reply ${msg.type}`);
    return { poses: msg.poses, timings: msg.timings };
  }

  /** Stop the running generation; the worker checks before every network call. */
  cancel(): void {
    this.worker.postMessage({ type: 'cancel', id: this.current } satisfies ToWorker);
  }
}

/**
 * The crowd page's handle on its sampling worker: load() and run(job) as promises, with step
 * progress and cancel(). Requests run one at a time in the worker, in the order sent. Failures
 * are EngineError (a headline and plain-language problems) or Cancelled.
 */
import type { CrowdJob, CrowdPose, CrowdTimings, FromCrowdWorker, RuntimeInfo, ToCrowdWorker } from './protocol';

/** A failure the user can act on: a headline and the list of plain-language problems. */
export class EngineError extends Error {
  constructor(message: string, readonly problems: string[] = []) {
    super(message);
  }
}

/** The request was cancelled before it finished. */
export class Cancelled extends Error {
  constructor() {
    super('cancelled');
  }
}

type Pending = {
  resolve: (msg: FromCrowdWorker) => void;
  reject: (e: Error) => void;
  onProgress?: (done: number, total: number) => void;
};

export class CrowdEngine {
  private worker: Worker;
  private nextId = 1;
  private pending = new Map<number, Pending>();

  constructor() {
    this.worker = new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' });
    this.worker.onmessage = (ev: MessageEvent<FromCrowdWorker>) => this.receive(ev.data);
    this.worker.onerror = (ev) => {
      const err = new EngineError(`the crowd's sampling worker failed: ${ev.message || 'unknown error (see the console)'}`);
      for (const p of this.pending.values()) p.reject(err);
      this.pending.clear();
    };
  }

  private receive(msg: FromCrowdWorker): void {
    const p = this.pending.get(msg.id);
    if (!p) return;
    if (msg.type === 'progress') {
      p.onProgress?.(msg.done, msg.total);
      return;
    }
    this.pending.delete(msg.id);
    if (msg.type === 'error') p.reject(new EngineError(msg.message, msg.problems));
    else if (msg.type === 'cancelled') p.reject(new Cancelled());
    else p.resolve(msg);
  }

  private request(make: (id: number) => ToCrowdWorker, transfer: Transferable[], onProgress?: Pending['onProgress']): Promise<FromCrowdWorker> {
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject, onProgress });
      this.worker.postMessage(make(id), transfer);
    });
  }

  /** Open model.onnx bytes with its parsed manifest; the ArrayBuffer is transferred. */
  async load(manifest: unknown, source: string, model: ArrayBuffer, threads: number): Promise<RuntimeInfo> {
    const msg = await this.request((id) => ({ type: 'load', id, manifest, source, model, threads }), [model]);
    if (msg.type !== 'loaded') throw new EngineError(`unexpected reply ${msg.type}`);
    return msg.info;
  }

  /** Generate one batch of agents; rejects with Cancelled after cancel(). */
  async run(job: CrowdJob, onProgress?: Pending['onProgress']): Promise<{ poses: CrowdPose[]; timings: CrowdTimings }> {
    const transfer = job.startX0 ? [job.startX0.buffer as ArrayBuffer] : [];
    const msg = await this.request((id) => ({ type: 'generate', id, job }), transfer, onProgress);
    if (msg.type !== 'result') throw new EngineError(`unexpected reply ${msg.type}`);
    return { poses: msg.poses, timings: msg.timings };
  }

  /** Stop every request still pending (the running one within one step). */
  cancel(): void {
    for (const id of this.pending.keys()) this.worker.postMessage({ type: 'cancel', id } satisfies ToCrowdWorker);
  }
}

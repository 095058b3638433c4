/**
 * A page's request/reply channel to a worker, used by the sampling Engine (./engine.ts).
 *
 * Every request carries a fresh id; the worker answers with messages of that id: any number of
 * 'progress', then one 'error' (rejects with EngineError), 'cancelled' (rejects with the client's
 * cancelled(msg)) or another reply (resolves). A crashed worker rejects everything pending.
 */

/** A failure the user can act on: a headline and the list of plain-language problems. */
export class EngineError extends Error {
  constructor(message: string, readonly problems: string[] = []) {
    super(message);
  }
}

/** The request was cancelled: `requestedAt` steps were done when the worker saw the request,
 *  `stoppedAt` when it stopped, of `total` (-1, -1, 0 when unknown). */
export class Cancelled extends Error {
  constructor(readonly requestedAt = -1, readonly stoppedAt = -1, readonly total = 0) {
    super('cancelled');
  }
}

type Reply = { type: string; id: number };
type Progress<From> = Extract<From, { type: 'progress' }>;

type Pending<From> = {
  resolve: (msg: From) => void;
  reject: (e: Error) => void;
  onProgress?: (msg: Progress<From>) => void;
};

export class WorkerClient<To, From extends Reply> {
  private nextId = 1;
  private pending = new Map<number, Pending<From>>();

  /** worker: the worker to talk to; what: its name in the error when it crashes. */
  constructor(private worker: Worker, what: string, private cancelled: (msg: From) => Error = () => new Cancelled()) {
    worker.onmessage = (ev: MessageEvent<From>) => this.receive(ev.data);
    worker.onerror = (ev) => {
      const err = new EngineError(`${what} failed: ${ev.message || 'unknown error (see the console)'}`);
      for (const p of this.pending.values()) p.reject(err);
      this.pending.clear();
    };
  }

  private receive(msg: From): void {
    const p = this.pending.get(msg.id);
    if (!p) return;
    if (msg.type === 'progress') {
      p.onProgress?.(msg as Progress<From>);
      return;
    }
    this.pending.delete(msg.id);
    if (msg.type === 'error') {
      const e = msg as unknown as { message: string; problems: string[] };
      p.reject(new EngineError(e.message, e.problems));
    } else if (msg.type === 'cancelled') p.reject(this.cancelled(msg));
    else p.resolve(msg);
  }

  /** Send make(id) (transferring `transfer`) and wait for its reply. */
  request(make: (id: number) => To, transfer: Transferable[] = [], onProgress?: (msg: Progress<From>) => void): Promise<From> {
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject, onProgress });
      this.worker.postMessage(make(id), transfer);
    });
  }

  /** Post a message that expects no reply of its own (a cancel). */
  post(msg: To): void {
    this.worker.postMessage(msg);
  }

  /** Ids of the requests still waiting for their reply. */
  pendingIds(): number[] {
    return [...this.pending.keys()];
  }
}

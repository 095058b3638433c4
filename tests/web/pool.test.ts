import { describe, expect, it } from 'vitest';
import type { Engine } from '../../web/src/runtime/engine';
import { EnginePool, poolShape } from '../../web/src/runtime/pool';
import type { GenerateParams } from '../../web/src/runtime/protocol';

/** An Engine stand-in: records what it was sent; generate() waits until released. */
class FakeEngine {
  loaded: ArrayBuffer[] = [];
  sent: number[] = [];
  cancels = 0;
  private gates: (() => void)[] = [];
  async load(_m: unknown, _s: string, model: ArrayBuffer, threads: number) {
    this.loaded.push(model);
    return { backend: 'wasm', threads, crossOriginIsolated: false, inputNames: [], outputNames: [], loadMs: 0 };
  }
  async generate(params: GenerateParams) {
    this.sent.push(params.seed);
    await new Promise<void>((r) => this.gates.push(r));
    return { poses: [], timings: { sampleMs: 0, netMs: 0, decodeMs: 0, lockMs: 0, netCalls: 0 } };
  }
  release(): void { this.gates.shift()?.(); }
  cancel(): void { this.cancels++; }
}

const job = (seed: number) => ({ batch: 1, frames: 10, steps: 2, mode: 'ddim', eta: 0, seed }) as GenerateParams;

describe('worker pool', () => {
  it('one worker per core (one core left to the page above two), at most four, one thread each', () => {
    expect(poolShape(1)).toEqual({ workers: 1, threads: 1 });
    expect(poolShape(2)).toEqual({ workers: 2, threads: 1 });
    expect(poolShape(3).workers).toBe(2);
    expect(poolShape(16).workers).toBe(4);
    expect(poolShape(0).workers).toBe(1);
    expect(poolShape(Number.NaN).workers).toBe(1);
  });

  it('gives every worker its own copy of the model and sends each batch to the least busy worker', async () => {
    const fakes: FakeEngine[] = [];
    const pool = new EnginePool(2, () => { const f = new FakeEngine(); fakes.push(f); return f as unknown as Engine; });
    const model = new Uint8Array([1, 2, 3]).buffer;
    const info = await pool.load({}, 'm.json', model, 1);
    expect(info.threads).toBe(1);
    expect(fakes[0].loaded[0]).not.toBe(fakes[1].loaded[0]);
    expect(Array.from(new Uint8Array(fakes[0].loaded[0]))).toEqual([1, 2, 3]);
    const runs = [pool.generate(job(1)), pool.generate(job(2)), pool.generate(job(3))];
    await Promise.resolve();
    expect(fakes[0].sent).toEqual([1, 3]);
    expect(fakes[1].sent).toEqual([2]);
    fakes[1].release();
    await runs[1];
    const fourth = pool.generate(job(4)); // worker 1 is free again
    await Promise.resolve();
    expect(fakes[1].sent).toEqual([2, 4]);
    pool.cancel();
    expect(fakes.map((f) => f.cancels)).toEqual([1, 1]);
    fakes[0].release(); fakes[0].release(); fakes[1].release();
    await Promise.all([runs[0], runs[2], fourth]);
    expect(() => new EnginePool(0)).toThrow(/at least one worker/);
  });
});

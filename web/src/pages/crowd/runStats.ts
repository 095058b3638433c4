/**
 * How long a crowd run (a new crowd, or regenerations while the queue was idle) has taken and
 * where its time went: what window.__crowd.lastRun and the info line report, and what
 * scripts/bench-steps.mjs tabulates (docs/benchmarks.md "Crowd: calibrated steps").
 */
import type { GenerateTimings } from '../../runtime/protocol';

export interface RunTimes {
  /** Summed over the run's batches: the workers' sampling loops, their session.run calls, their decoding and their foot locking, ms. */
  sampleMs: number;
  netMs: number;
  decodeMs: number;
  lockMs: number;
  /** Comparing several takes with the clip (core/takes.ts), in the workers, ms. */
  takesMs: number;
  /** The page's own handling of arriving agents (placing them; locking their feet when no worker did; main thread), ms. */
  arriveMs: number;
}

export class RunStats {
  /** performance.now() when the run started. */
  start = performance.now();
  batches = 0;
  netCalls = 0;
  times: RunTimes = { sampleMs: 0, netMs: 0, decodeMs: 0, lockMs: 0, takesMs: 0, arriveMs: 0 };

  /** A new run starts now. */
  reset(): void {
    this.start = performance.now();
    this.batches = 0;
    this.netCalls = 0;
    this.times = { sampleMs: 0, netMs: 0, decodeMs: 0, lockMs: 0, takesMs: 0, arriveMs: 0 };
  }

  /** One batch came back from a worker. */
  batch(t: GenerateTimings): void {
    this.batches++;
    this.netCalls += t.netCalls;
    this.times.sampleMs += t.sampleMs;
    this.times.netMs += t.netMs;
    this.times.decodeMs += t.decodeMs;
    this.times.lockMs += t.lockMs;
    this.times.takesMs += t.takesMs;
  }

  /** The page spent `ms` on an arriving agent. */
  arrived(ms: number): void {
    this.times.arriveMs += ms;
  }

  /** Milliseconds since the run started. */
  get wallMs(): number {
    return performance.now() - this.start;
  }
}

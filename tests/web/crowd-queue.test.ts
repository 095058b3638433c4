import { describe, expect, it } from 'vitest';
import { makeDiffusion, sampleSeed } from '../../web/src/core';
import { clipOffset, clipWindow, closenessStep, take_seed } from '../../web/src/core';
import type { GenerateParams, PoseData } from '../../web/src/runtime/protocol';
import { GenerationQueue, batchSpecs, jobWork, makeJob, modeFor, planCrowd, type AgentSpec, type QueueModel } from '../../web/src/pages/crowd/queue';

const diffusion = makeDiffusion({ schedule: 'cosine', timesteps: 1000, prediction: 'x0' });
const C = 3, clipFrames = 10;
const clip = Float32Array.from({ length: C * clipFrames }, (_, i) => i);
const model: QueueModel = { diffusion, channels: C, frameTime: 0.1, minFrames: 5, loopPad: 4, eta: 0, sampler: 'ddim', clip, clipFrames };

describe('closeness (SDEdit start)', () => {
  it('0 is pure noise; 1 is 1% of T; in between t0 falls linearly', () => {
    expect(closenessStep(0, 1000)).toBeUndefined();
    expect(closenessStep(1, 1000)).toBe(10);
    expect(closenessStep(0.5, 1000)).toBe(Math.round(10 + 989 * 0.5));
    expect(closenessStep(0.01, 1000)).toBe(Math.round(10 + 989 * 0.99));
    expect(() => closenessStep(1.5, 1000)).toThrow(/closeness is 1.5/);
  });

  it('the clip window wraps around the clip, per channel', () => {
    const w = clipWindow(clip, C, clipFrames, 4, 8);
    expect(Array.from(w)).toEqual([8, 9, 0, 1, 18, 19, 10, 11, 28, 29, 20, 21]);
    for (let s = 0; s < 50; s++) {
      const o = clipOffset(s, clipFrames);
      expect(Number.isInteger(o) && o >= 0 && o < clipFrames).toBe(true);
    }
  });
});

describe('crowd plan and batches', () => {
  const settings = { count: 12, seed: 5, minSeconds: 1, maxSeconds: 2, steps: 6, loop: false, closeness: 0, takes: 1 };

  it('draws each length from the range on a 0.5 s grid, seeded, sorted so equal lengths are neighbours', () => {
    const a = planCrowd(settings, model), b = planCrowd(settings, model);
    expect(a).toEqual(b);
    expect(a.every((s) => s.frames >= 10 && s.frames <= 20)).toBe(true);
    expect(new Set(a.map((s) => s.frames))).toEqual(new Set([10, 15, 20]));
    for (let i = 1; i < a.length; i++) expect(a[i].frames).toBeGreaterThanOrEqual(a[i - 1].frames);
    expect(a.map((s) => s.variant)).toEqual(a.map((s) => s.index));
    const fine = planCrowd({ ...settings, count: 2000, maxSeconds: 11 }, model, 0.1);
    expect(new Set(fine.map((s) => s.frames)).size).toBe(101); // every 0.1 s from 1 to 11 s drawn
    expect(planCrowd({ ...settings, seed: 6 }, model)).not.toEqual(a);
    expect(planCrowd({ ...settings, minSeconds: 0.1, maxSeconds: 0.1 }, model).every((s) => s.frames === 5)).toBe(true);
    expect(() => planCrowd({ ...settings, minSeconds: 3 }, model)).toThrow(/length range is 3 to 2 s/);
  });

  it('batches runs of equal length and consecutive variants; the batch seed makes sample k variant b0 + k', () => {
    const specs = planCrowd({ ...settings, minSeconds: 1, maxSeconds: 1 }, model);
    const batches = batchSpecs(specs, 5);
    expect(batches.map((b) => b.length)).toEqual([5, 5, 2]);
    const job = makeJob(batches[1], model);
    for (let k = 0; k < job.batch; k++) expect(sampleSeed(job.seed, k)).toBe(sampleSeed(5, 5 + k));
    const mixed = batchSpecs([specs[0], { ...specs[1], frames: 11 }, specs[2], specs[3]], 4);
    expect(mixed.map((b) => b.map((s) => s.index))).toEqual([[0], [1], [2, 3]]);
  });

  it('an SDEdit job carries t0 and one clip window per agent; work counts loop padding and fewer steps', () => {
    const specs = planCrowd({ ...settings, minSeconds: 1, maxSeconds: 1, closeness: 0.5 }, model).slice(0, 2);
    const job = makeJob(specs, model);
    expect(job.startStep).toBe(closenessStep(0.5, 1000));
    expect(job.startX0!.length).toBe(2 * C * 10);
    const off = clipOffset(sampleSeed(5, 1), clipFrames);
    expect(job.startX0![C * 10]).toBe(clip[off]); // agent 1, channel 0, frame 0
    const plain: AgentSpec = { ...specs[0], closeness: 0 };
    expect(jobWork([plain], model)).toBe(10 * 6);
    expect(jobWork([{ ...plain, loop: true }], model)).toBe((10 + 8) * 6);
    expect(jobWork([{ ...plain, closeness: 0.5 }], model)).toBeLessThan(10 * 6); // only the steps below t0
    expect(() => makeJob(specs, { ...model, clip: null })).toThrow(/needs the training clip/);
  });

  it('a job of several takes carries each take\'s clip windows from its own seed, costs takes times the work, and walking agents draw one', () => {
    const specs = planCrowd({ ...settings, minSeconds: 1, maxSeconds: 1, closeness: 0.5, takes: 3 }, model).slice(0, 2);
    const job = makeJob(specs, model);
    expect(job.takes).toBe(3);
    expect(job.startX0!.length).toBe(3 * 2 * C * 10);
    for (let j = 0; j < 3; j++) {
      for (let b = 0; b < 2; b++) {
        const off = clipOffset(sampleSeed(take_seed(5, j), b), clipFrames);
        expect(job.startX0![(j * 2 + b) * C * 10]).toBe(clip[off]); // take j, agent b, channel 0, frame 0
      }
    }
    expect(jobWork(specs, model)).toBe(3 * jobWork(specs.map((s) => ({ ...s, takes: 1 })), model));
    const walk = () => ({ x_known: new Float32Array(C * 10), mask: new Float32Array(C * 10), start: { position: [0, 0, 0], yaw: 0 } });
    const walking = makeJob(specs, { ...model, walk });
    expect(walking.takes).toBe(1);
    expect(walking.startX0!.length).toBe(2 * C * 10);
    const mixed = batchSpecs([specs[0], { ...specs[1], takes: 1 }], 4);
    expect(mixed.length).toBe(2); // different takes do not share a batch
  });

  it('a job carries the feet to lock its motions with only while the model has them ("Lock feet" on)', () => {
    const specs = planCrowd({ ...settings, minSeconds: 1, maxSeconds: 1 }, model).slice(0, 1);
    const feet = { up_axis: 1 as const, threshold: 0.1, legs: [{ chain: [0, 1], points: [2], floors: [0] }] };
    expect(makeJob(specs, model).feet).toBeUndefined();
    expect(makeJob(specs, { ...model, lockFeet: null }).feet).toBeUndefined();
    expect(makeJob(specs, { ...model, lockFeet: feet }).feet).toBe(feet);
  });

  it('jobs use the model\'s sampler: DPM-Solver++(2M) makes its steps\' calls from an SDEdit start too', () => {
    const solver: QueueModel = { ...model, sampler: 'dpmpp2m' };
    const specs = planCrowd({ ...settings, minSeconds: 1, maxSeconds: 1, closeness: 0.5 }, solver).slice(0, 1);
    expect(makeJob(specs, solver).mode).toBe('dpmpp2m');
    expect(makeJob(specs, model).mode).toBe('ddim');
    expect(jobWork(specs, solver)).toBe(10 * 6); // 6 calls from t0, where DDIM runs only the steps below it
    expect(jobWork(specs, model)).toBeLessThan(10 * 6);
  });

  it('a distilled student runs its own steps; any other count runs the solver on the model\'s network', () => {
    const student: QueueModel = { ...model, sampler: 'distilled', studentSteps: 6 };
    const at = (steps: number) => planCrowd({ ...settings, minSeconds: 1, maxSeconds: 1, steps, closeness: 0 }, student).slice(0, 1);
    expect(makeJob(at(6), student)).toMatchObject({ mode: 'distilled', steps: 6 });
    expect(makeJob(at(12), student)).toMatchObject({ mode: 'dpmpp2m', steps: 12 });
    expect(modeFor(student, 4)).toBe('dpmpp2m');
    expect(jobWork(at(6), student)).toBe(10 * 6);
  });

  it('a job carries the smoothing calibrated for its variety (1 - closeness); without a sampling object none', () => {
    const sampling = { smoothing: 1, smoothing_by_variety: [[0.5, 0.5], [0.9, 1], [1, 3]] };
    const at = (closeness: number, m: QueueModel) => makeJob(planCrowd({ ...settings, closeness }, m).slice(0, 1), m).smoothing;
    expect(at(0, { ...model, sampling })).toBe(3); // from noise: variety 1
    expect(at(0.1, { ...model, sampling })).toBeCloseTo(1, 12);
    expect(at(0.3, { ...model, sampling })).toBeCloseTo(0.75, 12);
    expect(at(0.3, model)).toBeUndefined(); // the worker falls back to the manifest's sampling.smoothing
  });
});

function fakePose(frames: number): PoseData {
  return { frames, joints: 1, trans: new Float64Array(frames * 3), rots: new Float64Array(frames * 9), cycle: null };
}

describe('generation queue', () => {
  it('runs every batch in order, reports one rising progress, and puts a regeneration first', async () => {
    const jobs: GenerateParams[] = [];
    const arrived: number[] = [];
    const progress: number[] = [];
    let idle: (e: unknown) => void = () => {};
    const finished = new Promise((r) => { idle = r; });
    const runner = async (job: GenerateParams, onStep: (d: number, t: number) => void) => {
      jobs.push(job);
      for (let s = 1; s <= 3; s++) { await Promise.resolve(); onStep(s, 3); }
      return Array.from({ length: job.batch }, () => fakePose(job.frames));
    };
    const q = new GenerationQueue(model, runner, {
      agent: (s) => arrived.push(s.index), progress: (d, t) => progress.push(d / t), idle: (e) => idle(e),
    }, 2);
    const specs = planCrowd({ count: 6, seed: 1, minSeconds: 1, maxSeconds: 1, steps: 3, loop: false, closeness: 0, takes: 1 }, model);
    q.add(specs);
    q.add([{ ...specs[4], seed: 99, variant: 0 }], true); // jumps ahead of the batches not yet started
    expect(await finished).toBeNull();
    expect(arrived).toEqual([0, 1, 4, 2, 3, 4, 5]);
    expect(jobs.map((j) => j.batch)).toEqual([2, 1, 2, 2]);
    for (let i = 1; i < progress.length; i++) expect(progress[i]).toBeGreaterThanOrEqual(progress[i - 1] - 1e-12);
    expect(progress[progress.length - 1]).toBe(1);
  });

  it('a failing batch stops the queue and reports the error; clear() drops the rest silently', async () => {
    let idleErr: unknown = 'not yet';
    const done = new Promise<void>((r) => {
      const q = new GenerationQueue(model, async () => { throw new Error('boom'); }, {
        agent: () => {}, progress: () => {}, idle: (e) => { idleErr = e; r(); },
      });
      q.add(planCrowd({ count: 3, seed: 1, minSeconds: 1, maxSeconds: 1, steps: 2, loop: false, closeness: 0, takes: 1 }, model));
    });
    await done;
    expect((idleErr as Error).message).toBe('boom');

    const arrived: number[] = [];
    let release: () => void = () => {};
    const gate = new Promise<void>((r) => { release = r; });
    const ended = new Promise<unknown>((r) => {
      const q = new GenerationQueue(model, async (job) => { await gate; return [fakePose(job.frames)]; }, {
        agent: (s) => arrived.push(s.index), progress: () => {}, idle: r,
      });
      q.add(planCrowd({ count: 3, seed: 1, minSeconds: 1, maxSeconds: 1, steps: 2, loop: false, closeness: 0, takes: 1 }, model));
      q.clear();
      release();
    });
    expect(await ended).toBeNull();
    expect(arrived).toEqual([]);
  });

  it('with parallel lanes runs that many batches at once, hands every agent over once, and idles once', async () => {
    let running = 0, most = 0, idles = 0;
    const arrived: number[] = [];
    const progress: number[] = [];
    let idle: (e: unknown) => void = () => {};
    const finished = new Promise((r) => { idle = r; });
    const runner = async (job: GenerateParams, onStep: (d: number, t: number) => void) => {
      running++;
      most = Math.max(most, running);
      // Batches of different lengths take different times, so lanes finish out of step.
      for (let s = 1; s <= job.frames / 5; s++) { await new Promise((r) => setTimeout(r, 1)); onStep(s, job.frames / 5); }
      running--;
      return Array.from({ length: job.batch }, () => fakePose(job.frames));
    };
    const q = new GenerationQueue(model, runner, {
      agent: (s) => arrived.push(s.index), progress: (d, t) => progress.push(d / t), idle: (e) => { idles++; idle(e); },
    }, 2, 3);
    const specs = planCrowd({ count: 13, seed: 1, minSeconds: 1, maxSeconds: 3, steps: 3, loop: false, closeness: 0, takes: 1 }, model);
    q.add(specs);
    expect(q.busy).toBe(true);
    expect(await finished).toBeNull();
    expect(most).toBe(3);
    expect([...arrived].sort((a, b) => a - b)).toEqual(specs.map((s) => s.index));
    for (let i = 1; i < progress.length; i++) expect(progress[i]).toBeGreaterThanOrEqual(progress[i - 1] - 1e-12);
    expect(progress[progress.length - 1]).toBe(1);
    expect(idles).toBe(1);
    expect(q.busy).toBe(false);
  });

  it('with parallel lanes a failing batch stops every lane; idle reports it once, after the running batches end', async () => {
    let started = 0, idles = 0, idleErr: unknown = 'not yet';
    const ended = new Promise<void>((r) => {
      const q = new GenerationQueue(model, async (job) => {
        const k = started++;
        await new Promise((res) => setTimeout(res, k === 0 ? 1 : 5));
        if (k === 0) throw new Error('boom');
        return [fakePose(job.frames)];
      }, { agent: () => {}, progress: () => {}, idle: (e) => { idles++; idleErr = e; r(); } }, 1, 2);
      q.add(planCrowd({ count: 6, seed: 1, minSeconds: 1, maxSeconds: 1, steps: 2, loop: false, closeness: 0, takes: 1 }, model));
    });
    await ended;
    await new Promise((res) => setTimeout(res, 20));
    expect((idleErr as Error).message).toBe('boom');
    expect(idles).toBe(1);
    expect(started).toBe(2); // the second lane's batch ran to its end; nothing after the failure started
  });
});


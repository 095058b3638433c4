/**
 * The crowd's sampling worker: owns one ONNX Runtime session and runs each batch of agents
 * through core sample(), optionally from a noised clip (SDEdit) and through loopNet.
 *
 * onnxruntime-web is loaded through ../app/ortRuntime.ts, as the single view's worker does.
 *
 * Cancel: before every network call the loop yields one macrotask (a MessageChannel round trip),
 * so a 'cancel' message is handled within one step.
 */
/// <reference lib="webworker" />
import type * as OrtTypes from 'onnxruntime-web';
import { decode, denormalize, makeDiffusion, parseManifest, sample, smoothTime } from '../core/index';
import type { Diffusion, Manifest } from '../core/index';
import { decodeLoop, loopNet, loopPad } from './loop';
import { loadOrt, openSession, runtimeInfo, sessionNet } from '../app/ortRuntime';
import type { CrowdJob, CrowdPose, FromCrowdWorker, ToCrowdWorker } from './protocol';

declare const self: DedicatedWorkerGlobalScope;

let ort: typeof OrtTypes | null = null;
let session: OrtTypes.InferenceSession | null = null;
let manifest: Manifest | null = null;
let diffusion: Diffusion | null = null;
let running: { id: number; abort: AbortController } | null = null;

function post(msg: FromCrowdWorker, transfer: Transferable[] = []): void {
  self.postMessage(msg, transfer);
}

async function load(msg: Extract<ToCrowdWorker, { type: 'load' }>): Promise<void> {
  const m = parseManifest(msg.manifest, msg.source);
  const rt = await loadOrt(msg.threads);
  ort = rt;
  const { session: s, loadMs, problems } = await openSession(rt, msg.model, m.model.file, m);
  if (problems.length) {
    await s.release();
    post({ type: 'error', id: msg.id, message: `${m.model.file} does not match ${msg.source}`, problems });
    return;
  }
  if (session) await session.release();
  session = s;
  manifest = m;
  diffusion = makeDiffusion(m.diffusion);
  post({ type: 'loaded', id: msg.id, info: runtimeInfo(rt, s, loadMs) });
}

async function generate(id: number, job: CrowdJob): Promise<void> {
  if (!session || !manifest || !ort || !diffusion) throw new Error('no model is loaded yet');
  const m = manifest, s = session, rt = ort;
  const C = m.features.num_channels, B = job.batch, L = job.frames;
  const abort = new AbortController();
  running = { id, abort };
  const { net: ortNet, stats } = sessionNet(rt, s, m, abort.signal);
  const net = job.loop ? loopNet(ortNet, loopPad(m)) : ortNet;
  const t0 = performance.now();
  let z: Float32Array;
  try {
    z = await sample(net, diffusion, C, {
      batch: B, frames: L, steps: job.steps, mode: 'ddim', eta: job.eta, seed: job.seed, signal: abort.signal,
      startStep: job.startStep, startX0: job.startX0,
      onStep: (done, total) => post({ type: 'progress', id, done, total }),
    });
  } catch (e) {
    if (abort.signal.aborted) {
      post({ type: 'cancelled', id });
      return;
    }
    throw e;
  } finally {
    running = null;
  }
  const sampleMs = performance.now() - t0;
  const t1 = performance.now();
  const x = denormalize(m, smoothTime(z, L, m.sampling?.smoothing ?? 0, job.loop), B, L);
  const poses: CrowdPose[] = [];
  for (let b = 0; b < B; b++) {
    const xb = x.subarray(b * C * L, (b + 1) * C * L);
    if (job.loop) {
      const { pose, cycle } = decodeLoop(m, xb, L);
      poses.push({ ...pose, cycle });
    } else {
      poses.push({ ...decode(m, xb, L), cycle: null });
    }
  }
  const decodeMs = performance.now() - t1;
  post({ type: 'result', id, poses, timings: { sampleMs, decodeMs, netCalls: stats.calls } },
    poses.flatMap((q) => [q.trans.buffer, q.rots.buffer]) as ArrayBuffer[]);
}

function describe(e: unknown): { message: string; problems: string[] } {
  const problems = (e as { problems?: unknown }).problems;
  return { message: e instanceof Error ? e.message : String(e), problems: Array.isArray(problems) ? problems.map(String) : [] };
}

self.onmessage = (ev: MessageEvent<ToCrowdWorker>) => {
  const msg = ev.data;
  if (msg.type === 'cancel') {
    if (running && running.id === msg.id) running.abort.abort();
    return;
  }
  const job = msg.type === 'load' ? load(msg) : generate(msg.id, msg.job);
  job.catch((e) => post({ type: 'error', id: msg.id, ...describe(e) }));
};

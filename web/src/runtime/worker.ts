/**
 * THE sampling worker, serving every page (runtime/protocol.ts): it owns the ONNX Runtime
 * session and runs the whole diffusion loop off the main thread, so no page ever freezes. A
 * request may loop (core loopNet) and start from the noised clip (SDEdit); the motions come back
 * decoded, with each loop's cycle transform, and with their feet locked too when the request
 * carries the feet (GenerateParams.feet: the crowd's "Lock feet"). A request for several takes
 * (GenerateParams.takes) samples the batch once per take and keeps each motion's take that shows
 * most of the training clip the page sent ('reference', core/takes.ts).
 *
 * onnxruntime-web is loaded through ./ortRuntime.ts, which keeps it out of every entry chunk.
 *
 * Jobs (load, warm-up, generate) run one after another: an ORT session runs one call at a time.
 * Cancel: the loop yields to the event loop once per step (a MessageChannel round trip, not a
 * clamped setTimeout), so a 'cancel' message is seen within one step; a request cancelled while
 * it still waits its turn is answered 'cancelled' without running.
 */
/// <reference lib="webworker" />
import type * as OrtTypes from 'onnxruntime-web';
import { contenders, coverage_reference, decode, decodeLoop, denormalize, join_width, lockWithFeet, loopNet, loopPad, makeDiffusion, parseManifest, restore_and_blend, sample, sizeProblem, smoothTime, prepare_take, coverage_of, novelty_of, take_seed, kept_takes, warmUpFrames } from '../core/index';
import type { CoverageReference, Diffusion, LocalPose, Manifest } from '../core/index';
import { loadOrt, openSession, runtimeInfo, sessionNet } from './ortRuntime';
import type { FromWorker, GenerateParams, GenerateTimings, PoseData, ToWorker } from './protocol';

declare const self: DedicatedWorkerGlobalScope;

let ort: typeof OrtTypes | null = null;
let session: OrtTypes.InferenceSession | null = null;
/** The few-step student's session (manifest model.student), run by mode 'distilled'; null: none loaded. */
let studentSession: OrtTypes.InferenceSession | null = null;
let manifest: Manifest | null = null;
let diffusion: Diffusion | null = null;
/** The training clip prepared for the takes' coverage (core/takes.ts); null: none given, one take only. */
let reference: CoverageReference | null = null;
let running: { id: number; abort: AbortController; done: number; total: number; requestedAt: number } | null = null;
/** Ids of generate requests cancelled before they started. */
const cancelledEarly = new Set<number>();
/** Progress messages are posted at most this often (and after the last step). */
const PROGRESS_MS = 30;

function post(msg: FromWorker, transfer: Transferable[] = []): void {
  self.postMessage(msg, transfer);
}

async function load(msg: Extract<ToWorker, { type: 'load' }>): Promise<void> {
  const m = parseManifest(msg.manifest, msg.source);
  const rt = await loadOrt(msg.threads);
  ort = rt;
  const { session: s, loadMs, problems } = await openSession(rt, msg.model, msg.modelName, m);
  if (problems.length) {
    await s.release();
    post({ type: 'error', id: msg.id, message: `${msg.modelName} does not match ${msg.source}`, problems });
    return;
  }
  let st: OrtTypes.InferenceSession | null = null;
  if (msg.student) {
    const opened = await openSession(rt, msg.student.bytes, msg.student.name, m);
    if (opened.problems.length) {
      await Promise.all([s.release(), opened.session.release()]);
      post({ type: 'error', id: msg.id, message: `${msg.student.name} does not match ${msg.source}`, problems: opened.problems });
      return;
    }
    st = opened.session;
  }
  if (session) await session.release();
  if (studentSession) await studentSession.release();
  session = s;
  studentSession = st;
  manifest = m;
  diffusion = makeDiffusion(m.diffusion);
  reference = null; // the page sends the new model's clip ('reference')
  post({ type: 'loaded', id: msg.id, info: runtimeInfo(rt, s, loadMs) });
}

async function generate(id: number, p: GenerateParams): Promise<void> {
  if (!session || !manifest || !ort || !diffusion) throw new Error('no model is loaded yet');
  if (cancelledEarly.delete(id)) {
    post({ type: 'cancelled', id, requestedAt: 0, stoppedAt: 0, total: 0 });
    return;
  }
  if (p.mode === 'distilled' && !studentSession) throw new Error('the distilled sampler needs the model\'s student network (manifest model.student), which was not loaded');
  if (p.mode === 'distilled' && p.steps !== manifest.model.student?.steps) {
    throw new Error(`the student was distilled for ${manifest.model.student?.steps} steps, asked for ${p.steps}`);
  }
  const m = manifest, s = p.mode === 'distilled' ? studentSession! : session, rt = ort, loop = p.loop ?? false;
  const C = m.features.num_channels, B = p.batch, L = p.frames;
  const tooLarge = sizeProblem('a generation', B, L + (loop ? 2 * loopPad(m) : 0), C); // the loop's padding included
  if (tooLarge) throw new Error(tooLarge);
  const takes = p.takes ?? 1, per = B * C * L;
  if (!(Number.isInteger(takes) && takes >= 1)) throw new Error(`takes must be a whole number of at least 1, got ${takes}`);
  if (takes > 1 && p.known) throw new Error('directed generation (an edit, a path) draws one take per motion; ask for takes: 1');
  if (takes > 1 && !reference) throw new Error('more than one take needs the training clip to compare the takes with, and none was given');
  if (p.startX0 && p.startX0.length !== takes * per) {
    throw new Error(`startX0 has ${p.startX0.length} values, expected takes * B * C * L = ${takes * per} for an SDEdit start`);
  }
  const abort = new AbortController();
  const run = { id, abort, done: 0, total: 0, requestedAt: -1 };
  running = run;
  let lastPost = -Infinity;
  const { net, stats } = sessionNet(rt, s, m, abort.signal);
  const t0 = performance.now();
  const drawn: Float32Array[] = [];
  try {
    for (let j = 0; j < takes; j++) {
      drawn.push(await sample(loop ? loopNet(net, loopPad(m)) : net, diffusion, C, {
        batch: B, frames: L, steps: p.steps, mode: p.mode, eta: p.eta, seed: take_seed(p.seed, j), signal: abort.signal,
        startStep: p.startStep, startX0: p.startX0?.subarray(j * per, (j + 1) * per), known: p.known, joinWidth: join_width(m),
        onStep: (done: number, total: number) => {
          run.done = j * total + done;
          run.total = takes * total;
          const now = performance.now();
          if (now - lastPost >= PROGRESS_MS || run.done === run.total) {
            lastPost = now;
            post({ type: 'progress', id, done: run.done, total: run.total, elapsedMs: now - t0 });
          }
        },
      }));
    }
  } catch (e) {
    if (abort.signal.aborted) {
      post({ type: 'cancelled', id, requestedAt: run.requestedAt, stoppedAt: run.done, total: run.total });
      return;
    }
    throw e;
  } finally {
    running = null;
  }
  const sampleMs = performance.now() - t0;
  const t1 = performance.now();
  const decoded = drawn.map((z) => decodePoses(m, z, p, B, L, loop));
  const decodeMs = performance.now() - t1;
  // Best of the takes (core/takes.ts): of each motion's takes that show nearly as much of the clip as its best, the most novel.
  const t2 = performance.now();
  let poses = decoded[0], coverage: GenerateTimings['coverage'] = null;
  if (takes > 1) {
    const prepared = decoded.map((d) => d.map((q) => prepare_take(reference!, q, m.frame_time))); // resampled and FK'd once for both measures
    const cover = prepared.map((d) => d.map((q) => coverage_of(reference!, q)));
    const ok = contenders(cover);
    const novelty = prepared.map((d, j) => d.map((q, b) => (ok[j][b] ? novelty_of(reference!, q) : -1)));
    const keep = kept_takes(cover, novelty);
    poses = keep.map((j, b) => ({ ...decoded[j][b], take: j, coverage: cover[j][b] }));
    const all = cover.flat().filter((c) => c >= 0), kept = keep.map((j, b) => cover[j][b]).filter((c) => c >= 0);
    coverage = all.length ? { kept: kept.reduce((a, c) => a + c, 0) / kept.length, all: all.reduce((a, c) => a + c, 0) / all.length } : null;
  }
  const takesMs = performance.now() - t2;
  // "Lock feet": locked here, beside the other workers' sampling, rather than on the page's thread.
  let lockMs = 0;
  if (p.feet) {
    const t3 = performance.now();
    for (const q of poses) {
      const l = lockWithFeet(m.skeleton, q, m.frame_time, p.feet);
      q.locked = { rots: l.pose.rots, report: l.report };
    }
    lockMs = performance.now() - t3;
  }
  post({ type: 'result', id, poses, timings: { sampleMs, netMs: stats.ms, decodeMs, lockMs, netCalls: stats.calls, takes, takesMs, coverage } },
    [...new Set(poses.flatMap((q) => [q.trans.buffer, q.rots.buffer, q.features!.buffer, ...(q.locked ? [q.locked.rots.buffer] : [])]))] as ArrayBuffer[]);
}

/** A batch's sampled features z (B, C, L) smoothed, with the fixed values put back and the joins
 *  blended on their generated side (shared/DIFFUSION.md "After sampling", "Joins"), and decoded. */
function decodePoses(m: Manifest, z: Float32Array, p: GenerateParams, B: number, L: number, loop: boolean): PoseData[] {
  const C = m.features.num_channels;
  const smooth = smoothTime(z, L, p.smoothing ?? m.sampling?.smoothing ?? 0, loop);
  if (p.known) restore_and_blend(smooth, p.known, L, join_width(m));
  const x = denormalize(m, smooth, B, L);
  const poses: PoseData[] = [];
  for (let b = 0; b < B; b++) {
    const xb = x.subarray(b * C * L, (b + 1) * C * L), features = smooth.slice(b * C * L, (b + 1) * C * L);
    if (loop) {
      const { pose, cycle } = decodeLoop(m, xb, L);
      poses.push({ ...pose, cycle, features });
    } else {
      poses.push({ ...decode(m, xb, L, p.starts?.[b]), cycle: null, features });
    }
  }
  return poses;
}

/** The training clip the takes are compared with (a 'reference' message), or null. */
function setReference(pose: LocalPose | null): void {
  if (!manifest) throw new Error('no model is loaded yet');
  reference = pose && coverage_reference(manifest.skeleton, pose, manifest.frame_time, manifest.features.up_axis);
}

/**
 * A few network calls on zeros right after loading. V8 compiles WASM lazily and tiers hot code
 * up to its optimizing compiler only after it ran a while, so the first generations are several
 * times slower than later ones; this moves part of that cost to the idle time after loading.
 */
async function warmUp(budgetMs: number): Promise<void> {
  if (!session || !manifest || !ort || budgetMs <= 0) return;
  const m = manifest, C = m.features.num_channels, L = warmUpFrames(m); // within the size cap, or 0
  if (!L) return;
  const own = m.sampling?.sampler === 'distilled' && studentSession ? studentSession : session; // the default sampler's network
  const { net } = sessionNet(ort, own, m, new AbortController().signal);
  const x = new Float32Array(C * L), t = new Float32Array([m.diffusion.timesteps - 1]);
  const t0 = performance.now();
  for (let i = 0; i < 50 && performance.now() - t0 < budgetMs; i++) await net(x, t, 1, C, L);
}

function describe(e: unknown): { message: string; problems: string[] } {
  const problems = (e as { problems?: unknown }).problems;
  return {
    message: e instanceof Error ? e.message : String(e),
    problems: Array.isArray(problems) ? problems.map(String) : [],
  };
}

let queue: Promise<void> = Promise.resolve();
function enqueue(job: () => Promise<void>, id: number): void {
  queue = queue.then(job).catch((e) => post({ type: 'error', id, ...describe(e) }));
}

self.onmessage = (ev: MessageEvent<ToWorker>) => {
  const msg = ev.data;
  if (msg.type === 'cancel') {
    if (running && running.id === msg.id) {
      running.requestedAt = running.done;
      running.abort.abort();
    } else {
      cancelledEarly.add(msg.id); // still queued behind another job
    }
    return;
  }
  if (msg.type === 'load') {
    enqueue(() => load(msg), msg.id);
    enqueue(() => warmUp(msg.warmupMs), -1);
  } else if (msg.type === 'reference') {
    enqueue(async () => {
      setReference(msg.pose);
      post({ type: 'done', id: msg.id });
    }, msg.id);
  } else {
    enqueue(() => generate(msg.id, msg.params), msg.id);
  }
};

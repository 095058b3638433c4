/**
 * Time the web core's judging of takes (web/src/core/takes.ts) under Node: the same JavaScript the
 * worker runs (V8), loaded through vite so that the TypeScript sources run unchanged.
 *
 * usage: node scripts/bench-takes.mjs MODEL_DIR TAKE.bvh [TAKE.bvh ...] [--runs R]
 *   -> one JSON line: the clip's and the takes' frames, ms to prepare the clip once
 *      (coverage_reference), and per take (medians over R runs, mean over the takes) ms to prepare
 *      it (prepare_take: resampling to 30 fps, FK, headings), to measure its coverage (coverage_of,
 *      with both motions' windows turned once) and the same with each window turned as it is
 *      compared (the path past ALIGNED_BUDGET, and the only one before 2026-12-21 evening), its
 *      novelty (novelty_of), the worker's path for a contender (prepare once, both measures) and the
 *      two-preparation path (take_coverage then take_novelty); and whether both coverage paths agree.
 * MODEL_DIR is a model folder (its clip.bvh is the training clip, its manifest gives the up axis),
 * each TAKE.bvh a generated motion of its skeleton (python -m trainer sample MODEL_DIR --takes 1).
 * The worker compares takes with the clip decoded from clip.f32; clip.bvh is the same clip as a file.
 * vite's file watcher is off so that its scan does not share the cores with the timed loops.
 */
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createServer } from 'vite';

const args = process.argv.slice(2);
const at = args.indexOf('--runs');
const runs = at >= 0 ? Number(args.splice(at, 2)[1]) : 5;
const [modelDir, ...takeFiles] = args;
if (!modelDir || !takeFiles.length || !(runs >= 1)) {
  console.error('usage: node scripts/bench-takes.mjs MODEL_DIR TAKE.bvh [TAKE.bvh ...] [--runs R]');
  process.exit(2);
}
const server = await createServer({ server: { middlewareMode: true, watch: null }, appType: 'custom', logLevel: 'error' });
try {
  const core = await server.ssrLoadModule(fileURLToPath(new URL('../web/src/core/index.ts', import.meta.url)));
  const clipFile = join(modelDir, 'clip.bvh');
  const clip = core.parseBvh(readFileSync(clipFile, 'utf8'), clipFile);
  const skel = clip.skeleton;
  const up = JSON.parse(readFileSync(join(modelDir, 'manifest.json'), 'utf8')).features.up_axis;
  const clipPose = core.localPoseFromBvh(skel, clip.data, clip.frames);
  const takes = takeFiles.map((f) => {
    const b = core.parseBvh(readFileSync(f, 'utf8'), f);
    return { pose: core.localPoseFromBvh(skel, b.data, b.frames), frameTime: b.frameTime };
  });
  const median = (f) => {
    f(); // warm-up (JIT)
    const ms = [];
    for (let i = 0; i < runs; i++) {
      const t0 = performance.now();
      f();
      ms.push(performance.now() - t0);
    }
    ms.sort((a, b) => a - b);
    return ms[Math.floor(ms.length / 2)];
  };
  const refMs = median(() => core.clip_windows(core.coverage_reference(skel, clipPose, clip.frameTime, up))); // with the clip's windows turned
  const ref = core.coverage_reference(skel, clipPose, clip.frameTime, up);
  const mean = (xs) => xs.reduce((a, x) => a + x, 0) / xs.length;
  const per = (f) => mean(takes.map((t) => median(() => f(t))));
  const prepared = takes.map((t) => core.prepare_take(ref, t.pose, t.frameTime));
  const slow = core.coverage_reference(skel, clipPose, clip.frameTime, up, 0); // no aligned windows: the path past ALIGNED_BUDGET
  const coverage = prepared.map((p) => core.coverage_of(ref, p));
  const same = prepared.every((p, k) => core.coverage_of(slow, p, 0) === coverage[k]);
  const out = {
    clipFrames: clip.frames, takeFrames: takes.map((t) => t.pose.frames), joints: skel.names.length, runs,
    referenceMs: refMs,
    prepareMs: per((t) => core.prepare_take(ref, t.pose, t.frameTime)),
    coverageMs: mean(prepared.map((p) => median(() => core.coverage_of(ref, p)))),
    coverageTurnedAsComparedMs: mean(prepared.map((p) => median(() => core.coverage_of(slow, p, 0)))),
    noveltyMs: mean(prepared.map((p) => median(() => core.novelty_of(ref, p)))),
    preparedOnceMs: per((t) => { const p = core.prepare_take(ref, t.pose, t.frameTime); core.coverage_of(ref, p); core.novelty_of(ref, p); }),
    preparedTwiceMs: per((t) => { core.take_coverage(ref, t.pose, t.frameTime); core.take_novelty(ref, t.pose, t.frameTime); }),
    sameCoverageBothPaths: same, coverage, novelty: prepared.map((p) => core.novelty_of(ref, p)),
    node: process.version,
  };
  console.log(JSON.stringify(out));
} finally {
  await server.close();
}

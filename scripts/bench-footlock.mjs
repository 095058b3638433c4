/**
 * Time the web core's foot locking (web/src/core/footlock.ts) under Node: the same JavaScript the
 * pages run (V8), loaded through vite so that the TypeScript sources run unchanged.
 *
 * usage: node scripts/bench-footlock.mjs CLIP.bvh MOTION.bvh [RUNS] [AGENTS]
 *   -> one JSON line: frames, joints, legs, ms per lock (median of RUNS; finds the feet in the clip each
 *      time), ms for AGENTS distinct copies through one FootLocker (the crowd: feet found once), and the
 *      process's CPU time over those (cpuMsForAgents, all threads: steadier than wall time on shared cores)
 * CLIP.bvh is the training clip (the feet's reference), MOTION.bvh a generated motion of the same skeleton.
 * vite's file watcher is off: its scan of the repository ran on the same two cores as the timed loops
 * (up to 1.5 s more for 200 agents before 2026-12-20).
 */
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { createServer } from 'vite';

const [clipFile, motionFile, runs = '20', agents = '200'] = process.argv.slice(2);
const server = await createServer({ server: { middlewareMode: true, watch: null }, appType: 'custom', logLevel: 'error' });
try {
  const core = await server.ssrLoadModule(fileURLToPath(new URL('../web/src/core/index.ts', import.meta.url)));
  const clip = core.parseBvh(readFileSync(clipFile, 'utf8'), clipFile);
  const motion = core.parseBvh(readFileSync(motionFile, 'utf8'), motionFile);
  const skel = clip.skeleton;
  const ref = core.localPoseFromBvh(skel, clip.data, clip.frames);
  const pose = core.localPoseFromBvh(skel, motion.data, motion.frames);
  const lock = (p) => core.footLock(skel, p, motion.frameTime, 1, ref);
  for (let i = 0; i < 3; i++) lock({ ...pose, rots: pose.rots.slice() }); // warm-up (JIT)
  const ms = [];
  let report = null;
  for (let i = 0; i < Number(runs); i++) {
    const p = { ...pose, rots: pose.rots.slice() };
    const t0 = performance.now();
    report = lock(p).report;
    ms.push(performance.now() - t0);
  }
  ms.sort((a, b) => a - b);
  const copies = Array.from({ length: Number(agents) }, () => ({ ...pose, rots: pose.rots.slice() }));
  const locker = new core.FootLocker(skel, motion.frameTime, 1, ref);
  const c0 = process.cpuUsage(), t0 = performance.now();
  for (const p of copies) locker.lock(p);
  const crowdMs = performance.now() - t0, cpu = process.cpuUsage(c0);
  console.log(JSON.stringify({ frames: pose.frames, joints: pose.joints, legs: report.legs, applied: report.applied,
    msPerLock: ms[Math.floor(ms.length / 2)], agents: Number(agents), msForAgents: crowdMs,
    cpuMsForAgents: (cpu.user + cpu.system) / 1000, node: process.version }));
} finally {
  await server.close();
}

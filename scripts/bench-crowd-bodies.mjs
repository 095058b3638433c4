/**
 * The "## Crowd: bodies" section of docs/benchmarks.md, run by `node scripts/bench-crowd.mjs
 * --bodies` (which opens the crowd page and hands over its page and helpers): the crowd drawn as
 * the model's character (view/crowdBodies.ts, one skinned copy per agent) against the sticks the
 * page draws otherwise, for 50 and 200 agents. 50 agents of `seconds` s are generated once; 200
 * replay them, newly placed (window.__crowd.replicate). Each case is measured REPEATS times over
 * 4 s, bodies and sticks alternating (the machine is shared), by bench-crowd.mjs's frames(): the mean
 * requestAnimationFrame interval, and per frame the posing time (JavaScript) and the
 * renderer.render() call (its CPU time).
 */
import { cpus } from 'node:os';

const COUNTS = [50, 200];
const REPEATS = 3;

/** The character's size as drawn: vertices, triangles, skin joints and materials of its GLB (fetched by the page). */
async function characterStats(page, url) {
  return page.evaluate(async (url) => {
    const buf = await (await fetch(url)).arrayBuffer(), view = new DataView(buf);
    const json = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 20, view.getUint32(12, true))));
    let vertices = 0, triangles = 0;
    for (const mesh of json.meshes) {
      for (const p of mesh.primitives) {
        vertices += json.accessors[p.attributes.POSITION].count;
        triangles += (p.indices !== undefined ? json.accessors[p.indices].count : json.accessors[p.attributes.POSITION].count) / 3;
      }
    }
    return { bytes: buf.byteLength, vertices, triangles, joints: json.skins?.[0]?.joints.length ?? 0, materials: json.materials?.length ?? 0 };
  }, url);
}

/** Measure and return the section's text (without its heading). */
export async function bodiesSection({ page, info, renderer, loadBefore, load, generate, frames, log, seconds, steps, manifest }) {
  const character = await page.evaluate(() => window.__crowd.character);
  if (!character) throw new Error(`the model ${info.model} has no character (its folder has no character.glb): there are no bodies to measure`);
  const stats = await characterStats(page, character);
  const sticks = (await page.isChecked('#solid-bones')) ? 'solid bones' : 'line bones';
  await generate(50);
  const t = {};
  for (const n of COUNTS) {
    t[n] = { bodies: [], sticks: [] };
    for (let r = 0; r < REPEATS; r++) {
      for (const mode of r % 2 ? ['sticks', 'bodies'] : ['bodies', 'sticks']) {
        await page.setChecked('#bodies', mode === 'bodies');
        t[n][mode].push(await frames(n));
      }
    }
  }
  await page.setChecked('#bodies', true);
  const loadAfter = load();
  const mean = (runs, k) => runs.reduce((s, x) => s + x[k], 0) / runs.length;
  const row = (n, mode) => {
    const runs = t[n][mode], frame = mean(runs, 'frameMs');
    return `| ${n} | ${mode === 'bodies' ? 'bodies' : sticks} | ${frame.toFixed(1)} (${runs.map((x) => x.frameMs.toFixed(1)).join(', ')}) | ${(1000 / frame).toFixed(1)} | ` +
      `${mean(runs, 'poseMs').toFixed(2)} (${runs.map((x) => x.poseMs.toFixed(2)).join(', ')}) | ${mean(runs, 'drawMs').toFixed(2)} (${runs.map((x) => x.drawMs.toFixed(2)).join(', ')}) |`;
  };
  const extra = (n, k) => (mean(t[n].bodies, k) - mean(t[n].sticks, k));
  const perAgent = (n, k) => ((1000 * extra(n, k)) / n).toFixed(0);
  const J = manifest.skeleton.names.length, E = manifest.skeleton.end_sites.length;
  return `
Measured by \`node scripts/bench-crowd.mjs --bodies\` on ${new Date().toISOString().slice(0, 16).replace('T', ' ')} UTC: the production build in headless
Debian Chromium (${info.ua.match(/Chrome\/[\d.]+/)?.[0] ?? 'Chromium'}, WebGL renderer "${renderer}", i.e. software rendering on the CPU: no GPU),
${cpus().length} CPU cores (${cpus()[0]?.model.trim() ?? 'unknown'}), viewport 1280x720, model "${info.model}" (${J} joints + ${E} End Sites). The machine's load
average (1 / 5 / 15 min) was ${loadBefore} at the start and ${loadAfter} at the end: other jobs shared the 2 cores, so every number
here is pessimistic for this machine.

The character is the bundled ${character} (scripts/make-spider-character.mjs): ${stats.vertices.toLocaleString('en')} vertices, ${stats.triangles.toLocaleString('en')} triangles,
${stats.joints} skin joints (the joints and End Sites), ${stats.materials} material (three's MeshStandardMaterial), ${(stats.bytes / 1000).toFixed(0)} kB. Every agent is its own
copy (SkeletonUtils.clone, own bones and material, the geometry shared): one skinned draw call per agent, skinned on the "GPU", here
SwiftShader on the CPU. ${50} agents of ${seconds} s (${steps} steps) were generated; 200 replay them, newly placed. Each row is the mean of ${REPEATS} windows of 4 s
(each window in parentheses), bodies and sticks alternating; the sticks are the page's own choice on this renderer (${sticks}, one draw call for
the whole crowd, plus the joints' points), the "Bodies" box off. No shadows.

- frame: the mean interval between requestAnimationFrame callbacks, what the user sees (the software rasterizer's work ends up here);
- posing: the page's JavaScript per frame, for every agent: the crowd's Poser (FK of the two frames around the playback time into
  preallocated buffers, blended: the points that picking and framing use), then for a body view/retarget.ts's poseCharacter at that
  fractional frame (FK of the same two frames again, world rotations slerped, every bone's local quaternion) and the world matrices of
  its ${stats.joints} bones; for sticks, the bone ends or matrices and the uploads;
- render call: the CPU time of renderer.render(): for bodies three's per-body skeleton update (bone matrices times inverse bind
  matrices, the bone texture upload) and one draw call per body; the skinning and shading themselves run in SwiftShader.

| agents | drawn as | frame (ms) | fps | posing (ms) | render call (ms) |
|---|---|---|---|---|---|
${COUNTS.flatMap((n) => [row(n, 'bodies'), row(n, 'sticks')]).join('\n')}

Bodies cost ${perAgent(200, 'poseMs')} µs of posing and ${perAgent(200, 'drawMs')} µs of render call per agent more than sticks at 200 agents
(${perAgent(50, 'poseMs')} and ${perAgent(50, 'drawMs')} µs at 50); the frame interval grows by ${extra(50, 'frameMs').toFixed(0)} ms at 50 agents and ${extra(200, 'frameMs').toFixed(0)} ms at 200.
A hardware-accelerated browser was not available to measure: there the skinning and shading run on a GPU, and the page's own
CPU work per frame is the posing and render-call columns.
`;
}

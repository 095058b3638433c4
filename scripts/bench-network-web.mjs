/**
 * Time onnxruntime-web (WASM backend, 1 thread) on ONNX files under Node: the same WASM code the
 * app's worker runs in the browser. Used by scripts/bench_network.py.
 *
 * usage: node scripts/bench-network-web.mjs CALLS FILE.onnx... -> one JSON line {file: ms per call}
 * Each model gets x of shape (1, C, 300) (C read from the model's input) and t = 500, 5 warm-up
 * calls, then the median of CALLS timed calls.
 */
import { readFileSync } from 'node:fs';
import * as ort from 'onnxruntime-web';

ort.env.wasm.numThreads = 1;
const [calls, ...files] = process.argv.slice(2);
const out = {};
for (const file of files) {
  const session = await ort.InferenceSession.create(readFileSync(file), { executionProviders: ['wasm'] });
  const C = Number(session.inputMetadata?.[0]?.shape?.[1] ?? process.env.CHANNELS);
  const x = new ort.Tensor('float32', Float32Array.from({ length: C * 300 }, (_, i) => Math.sin(i)), [1, C, 300]);
  const t = new ort.Tensor('float32', new Float32Array([500]), [1]);
  for (let i = 0; i < 5; i++) await session.run({ x, t });
  const ms = [];
  for (let i = 0; i < Number(calls); i++) {
    const t0 = performance.now();
    await session.run({ x, t });
    ms.push(performance.now() - t0);
  }
  ms.sort((a, b) => a - b);
  out[file] = ms[Math.floor(ms.length / 2)];
  await session.release();
}
console.log(JSON.stringify(out));

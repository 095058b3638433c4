/**
 * ONNX Runtime plumbing of the sampling worker (web/src/runtime/worker.ts). Import it only from
 * a worker.
 *
 * onnxruntime-web is imported dynamically, never from a page's entry chunk, and in its "extern
 * wasm" build (vite.config.ts aliases it) with explicit file URLs: ORT's own thread workers then
 * load the standalone ort-wasm-simd-threaded.mjs, not a Vite chunk (a Vite chunk with preload
 * code throws inside a worker and InferenceSession.create hangs forever).
 */
/// <reference lib="webworker" />
import ortWasmMjsUrl from 'onnxruntime-web-dist/ort-wasm-simd-threaded.mjs?url';
import ortWasmUrl from 'onnxruntime-web-dist/ort-wasm-simd-threaded.wasm?url';
import type * as OrtTypes from 'onnxruntime-web';
import { checkModelIO } from '../core/index';
import type { Manifest, Net } from '../core/index';
import type { RuntimeInfo } from './protocol';

declare const self: DedicatedWorkerGlobalScope;

let ort: typeof OrtTypes | null = null;

/** The ORT module, loaded once; `threads` WASM threads when the page is cross-origin isolated. */
export async function loadOrt(threads: number): Promise<typeof OrtTypes> {
  if (!ort) {
    ort = await import('onnxruntime-web/wasm');
    ort.env.wasm.wasmPaths = {
      mjs: new URL(ortWasmMjsUrl, self.location.href).href,
      wasm: new URL(ortWasmUrl, self.location.href).href,
    };
    ort.env.wasm.numThreads = self.crossOriginIsolated ? threads : 1;
  }
  return ort;
}

const channel = new MessageChannel();
const waiting: (() => void)[] = [];
channel.port1.onmessage = () => waiting.shift()?.();

/** One macrotask turn (a MessageChannel round trip, not a clamped setTimeout): lets queued
 *  'cancel' messages run between diffusion steps. */
export function yieldToEvents(): Promise<void> {
  return new Promise((resolve) => {
    waiting.push(resolve);
    channel.port2.postMessage(0);
  });
}

/** Every input's dims (numbers or symbolic names), or undefined when ORT does not tell them all. */
function tensorShapes(meta: readonly OrtTypes.InferenceSession.ValueMetadata[] | undefined): (number | string)[][] | undefined {
  if (!meta || !meta.every((m) => m.isTensor)) return undefined;
  return meta.map((m) => [...(m as OrtTypes.InferenceSession.TensorValueMetadata).shape]);
}

/**
 * An InferenceSession for `model` (the bytes of an .onnx file) and the ways its inputs and
 * outputs disagree with the manifest (checkModelIO; empty when they match). A model ORT cannot
 * open throws an Error naming `modelName`.
 */
export async function openSession(rt: typeof OrtTypes, model: ArrayBuffer, modelName: string, m: Manifest):
    Promise<{ session: OrtTypes.InferenceSession; loadMs: number; problems: string[] }> {
  const t0 = performance.now();
  let session: OrtTypes.InferenceSession;
  try {
    session = await rt.InferenceSession.create(new Uint8Array(model), { executionProviders: ['wasm'], graphOptimizationLevel: 'all' });
  } catch (e) {
    throw new Error(`${modelName}: ONNX Runtime could not open this model (${e instanceof Error ? e.message : String(e)})`);
  }
  const loadMs = performance.now() - t0;
  const problems = checkModelIO(m, [...session.inputNames], [...session.outputNames], tensorShapes(session.inputMetadata));
  return { session, loadMs, problems };
}

/**
 * The denoiser as the samplers' Net: each call first yields to the worker's message queue (so a
 * Cancel arrives) and throws an AbortError once `signal` is aborted, then runs the session on the
 * manifest's input and output names. stats counts the calls and their milliseconds in run().
 */
export function sessionNet(rt: typeof OrtTypes, session: OrtTypes.InferenceSession, m: Manifest, signal: AbortSignal):
    { net: Net; stats: { calls: number; ms: number } } {
  const [xName, tName] = [m.model.inputs[0].name, m.model.inputs[1].name];
  const outName = m.model.outputs[0].name;
  const stats = { calls: 0, ms: 0 };
  const net: Net = async (x, t, B, C, L) => {
    await yieldToEvents();
    if (signal.aborted) throw new DOMException('cancelled', 'AbortError');
    const feeds = { [xName]: new rt.Tensor('float32', x, [B, C, L]), [tName]: new rt.Tensor('float32', t, [B]) };
    const t0 = performance.now();
    const out = await session.run(feeds);
    stats.ms += performance.now() - t0;
    stats.calls++;
    const data = out[outName].data as Float32Array;
    for (const k in out) out[k].dispose();
    return data;
  };
  return { net, stats };
}

/** What a worker reports about a session it opened (the 'loaded' message). */
export function runtimeInfo(rt: typeof OrtTypes, session: OrtTypes.InferenceSession, loadMs: number): RuntimeInfo {
  return {
    backend: 'wasm', threads: rt.env.wasm.numThreads ?? 1, crossOriginIsolated: self.crossOriginIsolated,
    inputNames: [...session.inputNames], outputNames: [...session.outputNames], loadMs,
  };
}

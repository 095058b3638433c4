import { existsSync, readdirSync, rmSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { defineConfig } from 'vite';

// Cross-origin isolation (COOP + COEP) lets onnxruntime-web use several WASM threads;
// both the dev server and `vite preview` of the production build send the headers.
const isolation = {
  'Cross-Origin-Opener-Policy': 'same-origin',
  'Cross-Origin-Embedder-Policy': 'require-corp',
};

const ortDist = fileURLToPath(new URL('./node_modules/onnxruntime-web/dist/', import.meta.url));
// Every page of the app (web/*.html) is an entry of the production build.
const pages = Object.fromEntries(['index', 'crowd']
  .map((name) => [name, fileURLToPath(new URL(`./web/${name}.html`, import.meta.url))])
  .filter(([, path]) => existsSync(path)));

// The trainer keeps its resumable checkpoint.pt beside model.onnx; a model trained straight into
// web/public/models/<name>/ must not ship it (8 MB the page never reads).
const dropCheckpoints = {
  name: 'herd-drop-checkpoints',
  closeBundle() {
    const models = fileURLToPath(new URL('./dist/models/', import.meta.url));
    if (!existsSync(models)) return;
    for (const d of readdirSync(models, { withFileTypes: true })) {
      if (d.isDirectory()) rmSync(`${models}${d.name}/checkpoint.pt`, { force: true });
    }
  },
};

export default defineConfig({
  plugins: [dropCheckpoints],
  root: 'web',
  publicDir: 'public',
  base: './',
  // three.js alone is ~700 kB minified; ORT's 15 MB .wasm is a separate asset.
  build: { outDir: '../dist', emptyOutDir: true, target: 'es2022', chunkSizeWarningLimit: 1024, rolldownOptions: { input: pages } },
  server: { headers: isolation, fs: { allow: ['..'] } },
  preview: { headers: isolation },
  worker: { format: 'es' },
  // Not pre-bundled: ORT's runtime files must stay the standalone files it loads by URL.
  optimizeDeps: { exclude: ['onnxruntime-web', 'onnxruntime-web-dist'] },
  resolve: {
    alias: [
      // ORT's "extern wasm" build: it loads ort-wasm-simd-threaded.mjs/.wasm from env.wasm.wasmPaths
      // (set by web/src/runtime/ortRuntime.ts), so ORT's thread workers never load a Vite chunk.
      { find: /^onnxruntime-web\/wasm$/, replacement: `${ortDist}ort.wasm.min.mjs` },
      // The two runtime files themselves, imported with ?url so the build copies them as assets.
      { find: /^onnxruntime-web-dist\//, replacement: ortDist },
    ],
  },
});

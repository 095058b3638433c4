/**
 * A small static server for the production build (dist/), cross-origin isolated like
 * `vite preview` (COOP/COEP), used by the browser tests and scripts/bench-web.mjs.
 *
 * Routes: / -> dist/; /models/ -> $HERD_MODELS when set (a folder with index.json and model
 * folders, for trying another model without rebuilding), else dist/models/; /__test/ ->
 * tests/browser/pages/; /__three/ -> node_modules/three/ (for three's own BVHLoader).
 * Listens on 127.0.0.1 only, on a free port.
 */
import { createServer } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, normalize, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

/** Headless Debian Chromium flags for the tests and the benchmark. */
export const CHROMIUM_ARGS_LIST = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--no-first-run'];

export const ROOT = resolve(fileURLToPath(new URL('../..', import.meta.url)));

const TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript', '.mjs': 'text/javascript', '.css': 'text/css',
  '.json': 'application/json', '.wasm': 'application/wasm', '.onnx': 'application/octet-stream',
  '.f32': 'application/octet-stream', '.bvh': 'text/plain; charset=utf-8', '.png': 'image/png', '.svg': 'image/svg+xml',
};

function routes() {
  const models = process.env.HERD_MODELS ? resolve(process.env.HERD_MODELS) : join(ROOT, 'dist', 'models');
  return [
    ['/models/', models],
    ['/__test/', join(ROOT, 'tests', 'browser', 'pages')],
    ['/__three/', join(ROOT, 'node_modules', 'three')],
    ['/', join(ROOT, 'dist')],
  ];
}

/** Start serving; resolves to { url, close() }. */
export async function serve() {
  const table = routes();
  const server = createServer(async (req, res) => {
    const path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    const [prefix, dir] = table.find(([p]) => path.startsWith(p));
    let file = normalize(join(dir, path.slice(prefix.length)));
    const headers = {
      'Cross-Origin-Opener-Policy': 'same-origin',
      'Cross-Origin-Embedder-Policy': 'require-corp',
      'Cross-Origin-Resource-Policy': 'same-origin',
      'Cache-Control': 'no-store',
    };
    try {
      if (!file.startsWith(dir)) throw new Error('outside');
      if ((await stat(file)).isDirectory()) file = join(file, 'index.html');
      const body = await readFile(file);
      res.writeHead(200, { ...headers, 'Content-Type': TYPES[extname(file)] ?? 'application/octet-stream' });
      res.end(body);
    } catch {
      res.writeHead(404, { ...headers, 'Content-Type': 'text/plain' });
      res.end(`not found: ${path}`);
    }
  });
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  const { port } = server.address();
  return { url: `http://127.0.0.1:${port}/`, close: () => new Promise((ok) => server.close(ok)) };
}

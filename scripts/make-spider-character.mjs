/**
 * node scripts/make-spider-character.mjs: writes web/public/models/spider/character.glb, the
 * bundled spider model's character (a simple skinned spider body on the skeleton of
 * web/public/models/spider/clip.bvh; what it holds: scripts/spiderCharacter.ts).
 *
 * usage: node scripts/make-spider-character.mjs [--out PATH]
 * The TypeScript sources run unchanged, loaded through vite. Not needed at test time:
 * tests/web/character-asset.test.ts rebuilds the file in memory and fails when the committed one
 * is stale (then run this script again and commit the file).
 */
import { readFileSync, renameSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { createServer } from 'vite';

const args = process.argv.slice(2);
const at = args.indexOf('--out');
const clip = fileURLToPath(new URL('../web/public/models/spider/clip.bvh', import.meta.url));
const out = at >= 0 ? args[at + 1] : fileURLToPath(new URL('../web/public/models/spider/character.glb', import.meta.url));

const server = await createServer({ server: { middlewareMode: true }, appType: 'custom', logLevel: 'error' });
const load = (path) => server.ssrLoadModule(fileURLToPath(new URL(path, import.meta.url)));
try {
  await load('../tests/web/glb.ts'); // gives node the FileReader that GLTFExporter reads its buffers with
  const mod = await load('./spiderCharacter.ts');
  const glb = await mod.spiderCharacterGlb(readFileSync(clip, 'utf8'), 'web/public/models/spider/clip.bvh');
  writeFileSync(`${out}.tmp`, new Uint8Array(glb));
  renameSync(`${out}.tmp`, out);
  process.stderr.write(`wrote ${out} (${glb.byteLength} bytes)\n`);
} finally {
  await server.close();
}

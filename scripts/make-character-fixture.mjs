/**
 * node scripts/make-character-fixture.mjs: writes the test characters of tests/fixtures/ (what
 * they hold: tests/fixtures/character-fixture.ts), on the skeleton of the bundled spider's
 * web/public/models/spider/clip.bvh:
 *   character-spider.glb   the spider's joints under mixed names (mixamorig:, Armature|, case,
 *                          spaces), own bone axes, other units, a turned and scaled armature, a
 *                          twist bone and a leaf bone the skeleton lacks, its last leaf joint missing
 *   character-nomatch.glb  the same body with bones named Bone.000, Bone.001, ... (no joint matches)
 *   character-static.glb   a plain box, no skin (not a character)
 *   character-spider.fbx   character-spider.glb's character as ASCII FBX 7.4, three bones' node
 *                          rotations off the skin's bind pose (tests/fixtures/character-fbx.ts)
 * The browser test drops them; tests/web/retarget.test.ts fails when they differ from a fresh build.
 * The TypeScript sources run unchanged, loaded through vite.
 */
import { readFileSync, renameSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { createServer } from 'vite';

const clip = fileURLToPath(new URL('../web/public/models/spider/clip.bvh', import.meta.url));
const dir = fileURLToPath(new URL('../tests/fixtures/', import.meta.url));

const server = await createServer({ server: { middlewareMode: true }, appType: 'custom', logLevel: 'error' });
const load = (path) => server.ssrLoadModule(fileURLToPath(new URL(path, import.meta.url)));
try {
  await load('../tests/web/glb.ts'); // gives node the FileReader that GLTFExporter reads its buffers with
  const core = await load('../web/src/core/index.ts');
  const mod = await load('../tests/fixtures/character-fixture.ts');
  const sk = core.parseBvh(readFileSync(clip, 'utf8'), clip).skeleton;
  for (const [file, make] of Object.entries(mod.fixtures(sk))) {
    const glb = await mod.toGlb(make());
    writeFileSync(`${dir}${file}.tmp`, new Uint8Array(glb));
    renameSync(`${dir}${file}.tmp`, `${dir}${file}`);
    process.stderr.write(`wrote tests/fixtures/${file} (${glb.byteLength} bytes)\n`);
  }
  const fbx = (await load('../tests/fixtures/character-fbx.ts')).spiderFbx(sk);
  writeFileSync(`${dir}character-spider.fbx.tmp`, fbx);
  renameSync(`${dir}character-spider.fbx.tmp`, `${dir}character-spider.fbx`);
  process.stderr.write(`wrote tests/fixtures/character-spider.fbx (${fbx.length} bytes)\n`);
} finally {
  await server.close();
}

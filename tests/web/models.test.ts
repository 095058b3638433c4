/**
 * runtime/models.ts: a model folder's optional character. A bundled folder's character.glb is
 * fetched when there (HTTP 404, or the dev server's HTML fallback, means none; any other failure
 * is a ModelFileError naming the URL), and a .glb / .gltf / .fbx among dropped files is the
 * model's character. fetch and document.baseURI are stubbed; nothing is served.
 */
import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { ModelFileError, fetchModel, readDroppedFiles } from '../../web/src/runtime/models';

const BASE = 'http://herd.test/app/';
const glb = new Uint8Array([0x67, 0x6c, 0x54, 0x46, 2, 0, 0, 0]).buffer;
/** The served folder models/spider/: URL -> response maker; a URL not listed is a 404. */
function serveSpider(character: () => Response | Promise<Response>): string[] {
  const asked: string[] = [];
  const files: Record<string, () => Response | Promise<Response>> = {
    'models/spider/manifest.json': () => new Response(JSON.stringify({ model: { file: 'model.onnx' }, clip: { bvh: 'clip.bvh', features: 'clip.f32' } })),
    'models/spider/model.onnx': () => new Response(new Uint8Array([1, 2, 3])),
    'models/spider/clip.bvh': () => new Response('HIERARCHY'),
    'models/spider/clip.f32': () => new Response(new Float32Array([0.5, 1.5])),
    'models/spider/character.glb': character,
  };
  vi.stubGlobal('fetch', vi.fn(async (url: string) => {
    asked.push(url);
    const make = files[url.slice(BASE.length)];
    return make ? make() : new Response('not found', { status: 404, statusText: 'Not Found' });
  }));
  return asked;
}

beforeEach(() => { vi.stubGlobal('document', { baseURI: BASE }); });
afterEach(() => { vi.unstubAllGlobals(); });

describe('a bundled model folder\'s character', () => {
  it('is read when character.glb is there', async () => {
    const asked = serveSpider(() => new Response(glb, { headers: { 'Content-Type': 'model/gltf-binary' } }));
    const m = await fetchModel('spider');
    expect(asked).toContain(`${BASE}models/spider/character.glb`);
    expect(m.character?.name).toBe('models/spider/character.glb');
    expect(new Uint8Array(m.character!.bytes)).toEqual(new Uint8Array(glb));
    expect(m.clipBvh).toBe('HIERARCHY');
  });

  it('is null on HTTP 404, and on the dev server\'s index.html fallback', async () => {
    serveSpider(() => new Response('not found', { status: 404, statusText: 'Not Found' }));
    expect((await fetchModel('spider')).character).toBeNull();
    serveSpider(() => new Response('<!doctype html><html></html>', { headers: { 'Content-Type': 'text/html; charset=utf-8' } }));
    expect((await fetchModel('spider')).character).toBeNull();
  });

  it('any other failure is a ModelFileError naming the URL', async () => {
    const url = `${BASE}models/spider/character.glb`;
    serveSpider(() => new Response('boom', { status: 500, statusText: 'Internal Server Error' }));
    const e = await fetchModel('spider').catch((x) => x);
    expect(e).toBeInstanceOf(ModelFileError);
    expect(e.message).toContain('models/spider/character.glb');
    expect(e.problems).toEqual([`${url}: HTTP 500 Internal Server Error`]);
    serveSpider(() => { throw new TypeError('network down'); });
    const n = await fetchModel('spider').catch((x) => x);
    expect(n).toBeInstanceOf(ModelFileError);
    expect(n.problems).toEqual([`${url}: network down`]);
  });
});

describe('dropped model files with a character', () => {
  const file = (name: string, body: BlobPart = 'x') => new File([body], name);
  const model = () => [file('model.onnx'), file('manifest.json', '{}'), file('clip.bvh', 'HIERARCHY'), file('checkpoint.pt')];

  it('take a .glb, .gltf or .fbx among them as the character', async () => {
    for (const name of ['character.glb', 'Spider.GLTF', 'creature.fbx']) {
      const m = await readDroppedFiles([...model(), file(name, new Uint8Array(glb))]);
      expect(m.character?.name).toBe(name);
      expect(new Uint8Array(m.character!.bytes)).toEqual(new Uint8Array(glb));
      expect(m.used).toContain(name);
      expect(m.ignored).toEqual(['checkpoint.pt']);
    }
  });

  it('take the student network the manifest names, and ask for it when it is missing', async () => {
    const manifest = JSON.stringify({ model: { file: 'model.onnx', student: { file: 'student.onnx', steps: 8 } } });
    const files = [file('model.onnx', 'teacher'), file('manifest.json', manifest), file('student.onnx', 'student')];
    const m = await readDroppedFiles(files);
    expect(m.modelName).toBe('model.onnx');
    expect(new TextDecoder().decode(m.model)).toBe('teacher');
    expect(m.student?.name).toBe('student.onnx');
    expect(new TextDecoder().decode(m.student!.bytes)).toBe('student');
    expect(m.used).toContain('student.onnx');
    const e = await readDroppedFiles(files.slice(0, 2)).catch((x) => x);
    expect(e).toBeInstanceOf(ModelFileError);
    expect(e.problems).toEqual(['the manifest names a student network student.onnx (model.student.file): drop it with the other files']);
    expect((await readDroppedFiles(model())).student).toBeNull();
    const two = await readDroppedFiles([...model(), file('student.onnx')]).catch((x) => x); // not named by this manifest
    expect(two.problems).toEqual(['expected one .onnx model file, got 2 (model.onnx, student.onnx)']);
  });

  it('have no character without one, and refuse two', async () => {
    expect((await readDroppedFiles(model())).character).toBeNull();
    const e = await readDroppedFiles([...model(), file('a.glb'), file('b.fbx')]).catch((x) => x);
    expect(e).toBeInstanceOf(ModelFileError);
    expect(e.problems).toEqual(['expected at most one character (.glb, .gltf, .fbx), got 2 (a.glb, b.fbx)']);
  });
});

/**
 * Where models come from: the bundled list (models/index.json, served from web/public/models/)
 * or files a user drops or picks at run time (model.onnx + manifest.json, optionally clip.bvh,
 * clip.f32 and a character: character.glb in a bundled folder, any one .glb / .gltf / .fbx among
 * dropped files). Either way the result is a ModelFiles; nothing is validated here beyond "is it
 * there and is it JSON" — parseManifest and the worker's checkModelIO do the rest, and the
 * character is read by view/character.ts.
 */

export interface ModelIndexEntry {
  name: string;
  path: string;
  source_file: string;
  joints: number;
  frames: number;
  fps: number;
  date: string;
}

export interface ModelIndex {
  default: string | null;
  models: ModelIndexEntry[];
}

export interface ModelFiles {
  /** Where the manifest came from, for messages ("models/spider/manifest.json", "dropped manifest.json"). */
  source: string;
  manifest: unknown;
  model: ArrayBuffer;
  modelName: string;
  clipBvh: string | null;
  /** The clip BVH's file name, for messages (the manifest's clip.bvh, or the dropped file's name). */
  clipBvhName: string | null;
  /** NORMALIZED clip features, (C, clip_frames) float32. */
  clipFeatures: Float32Array | null;
  /** The few-step student network (manifest model.student.file), its bytes and name; null when the model has none. */
  student: { bytes: ArrayBuffer; name: string } | null;
  /** A skinned character whose bones are named as the joints (GLB, glTF or FBX bytes), with its file name for messages; null when the model has none. */
  character: { bytes: ArrayBuffer; name: string } | null;
  /** Dropped or picked files: the names read, and those left alone (checkpoint.pt, ...). */
  used: string[];
  ignored: string[];
}

/** How a user turns a BVH clip into a model this page opens. */
export const TRAIN_HINT = 'npm run train -- CLIP.bvh --out web/public/models/NAME';

/** A problem the user can fix, with the plain-language details. */
export class ModelFileError extends Error {
  constructor(message: string, readonly problems: string[] = []) {
    super(message);
  }
}

function parseJson(text: string, source: string): unknown {
  try {
    return JSON.parse(text);
  } catch (e) {
    throw new ModelFileError(`${source} is not valid JSON`, [`${source}: ${(e as Error).message}`]);
  }
}

/**
 * The response for `url`; a ModelFileError naming `what` and the URL when it fails, except that
 * with `missingOk` a missing file gives null: HTTP 404, or an HTML page (the dev server answers a
 * missing file with the app's index.html; no file asked for this way is HTML).
 */
async function fetchOk(url: string, what: string): Promise<Response>;
async function fetchOk(url: string, what: string, missingOk: true): Promise<Response | null>;
async function fetchOk(url: string, what: string, missingOk = false): Promise<Response | null> {
  let r: Response;
  try {
    r = await fetch(url);
  } catch (e) {
    throw new ModelFileError(`could not fetch ${what}`, [`${url}: ${(e as Error).message}`]);
  }
  if (missingOk && (r.status === 404 || (r.ok && /^text\/html/i.test(r.headers.get('content-type') ?? '')))) return null;
  if (!r.ok) throw new ModelFileError(`could not fetch ${what}`, [`${url}: HTTP ${r.status} ${r.statusText}`]);
  return r;
}

/** The bundled models' folder (web/public/models/, served as models/). */
const base = (): URL => new URL('models/', document.baseURI);

export async function fetchIndex(): Promise<ModelIndex> {
  const url = new URL('index.json', base()).href;
  const r = await fetchOk(url, 'the list of bundled models');
  const idx = parseJson(await r.text(), 'models/index.json') as Partial<ModelIndex>;
  if (!idx || !Array.isArray(idx.models)) {
    throw new ModelFileError('models/index.json has no "models" list', ['models/index.json: expected {"default": path, "models": [...]}']);
  }
  return { default: idx.default ?? null, models: idx.models };
}

/** Fill a model <select> with the index's models (option value: the folder path, text: label(entry))
 *  and return the path to open first: `preferred` when given, else the index's default, else its
 *  first model; null when the index lists none. */
export function fillModelSelect(sel: HTMLSelectElement, index: ModelIndex, label: (e: ModelIndexEntry) => string,
  preferred: string | null = null): string | null {
  sel.replaceChildren(...index.models.map((e) => {
    const o = document.createElement('option');
    o.value = e.path;
    o.textContent = label(e);
    return o;
  }));
  const first = preferred ?? index.default ?? index.models[0]?.path ?? null;
  if (first) sel.value = first;
  return first;
}

/** The files of a bundled model folder (path relative to models/); its character.glb is optional (HTTP 404: none). */
export async function fetchModel(path: string): Promise<ModelFiles> {
  const folder = new URL(path.replace(/\/?$/, '/'), base());
  const source = `models/${path}/manifest.json`;
  const manifest = parseJson(await (await fetchOk(new URL('manifest.json', folder).href, source)).text(), source) as
    { model?: { file?: string; student?: { file?: string } }; clip?: { bvh?: string; features?: string } };
  const file = manifest?.model?.file ?? 'model.onnx';
  const model = await (await fetchOk(new URL(file, folder).href, `models/${path}/${file}`)).arrayBuffer();
  const studentFile = manifest?.model?.student?.file;
  let student: ModelFiles['student'] = null;
  if (typeof studentFile === 'string') {
    const name = `models/${path}/${studentFile}`;
    student = { bytes: await (await fetchOk(new URL(studentFile, folder).href, `the model's student network ${name}`)).arrayBuffer(), name };
  }
  const optional = async (name: string | undefined) => {
    if (!name) return null;
    const r = await fetch(new URL(name, folder).href);
    return r.ok ? r : null;
  };
  const bvh = await optional(manifest?.clip?.bvh);
  const f32 = await optional(manifest?.clip?.features);
  const charName = `models/${path}/${CHARACTER_FILE}`;
  const char = await fetchOk(new URL(CHARACTER_FILE, folder).href, `the model's character ${charName}`, true);
  return {
    source, manifest, model, modelName: `models/${path}/${file}`, student,
    clipBvh: bvh ? await bvh.text() : null,
    clipBvhName: bvh ? `models/${path}/${manifest.clip!.bvh}` : null,
    clipFeatures: f32 ? new Float32Array(await f32.arrayBuffer()) : null,
    character: char ? { bytes: await char.arrayBuffer(), name: charName } : null,
    used: [], ignored: [],
  };
}

/** The character file a bundled model folder may hold. */
export const CHARACTER_FILE = 'character.glb';
/** Extensions of a character among dropped or picked model files. */
const CHARACTER_EXTS = ['.glb', '.gltf', '.fbx'];

/**
 * Sort dropped or picked files by extension: exactly one .onnx and one .json (and the student .onnx
 * the manifest names in model.student.file, which must come too), at most one .bvh,
 * one .f32 and one character (.glb, .gltf or .fbx); anything else (the trainer's checkpoint.pt, a README) is ignored and listed in
 * `ignored`. A BVH alone is a clip, not a model: the error says how to train it.
 */
export async function readDroppedFiles(files: File[]): Promise<ModelFiles> {
  const by = (ext: string) => files.filter((f) => f.name.toLowerCase().endsWith(ext));
  const onnxAll = by('.onnx'), json = by('.json'), bvh = by('.bvh'), f32 = by('.f32');
  const chars = files.filter((f) => CHARACTER_EXTS.some((e) => f.name.toLowerCase().endsWith(e)));
  if (!onnxAll.length && !json.length && bvh.length) {
    throw new ModelFileError(`${bvh.map((f) => f.name).join(', ')} ${bvh.length > 1 ? 'are clips' : 'is a clip'}, not a model: train it first`, [
      `a model is the folder the trainer writes: model.onnx and manifest.json (with clip.bvh and clip.f32 beside them)`,
      `train one with: ${TRAIN_HINT} (then pick it in the list, or drop that folder's files here)`]);
  }
  const problems: string[] = [];
  const names = (fs: File[]) => (fs.length ? ` (${fs.map((f) => f.name).join(', ')})` : '');
  const source = json.length === 1 ? `dropped ${json[0].name}` : 'dropped files';
  const manifest = json.length === 1 ? parseJson(await json[0].text(), source) : null;
  // The manifest may name a second network, the few-step student (model.student.file).
  const studentFile = (manifest as { model?: { student?: { file?: unknown } } } | null)?.model?.student?.file;
  const studentDrop = typeof studentFile === 'string' ? onnxAll.filter((f) => f.name === studentFile) : [];
  const onnx = onnxAll.filter((f) => !studentDrop.includes(f));
  if (onnx.length !== 1) problems.push(`expected one .onnx model file, got ${onnx.length}${names(onnx)}`);
  if (json.length !== 1) problems.push(`expected one manifest .json file, got ${json.length}${names(json)}`);
  if (typeof studentFile === 'string' && !studentDrop.length) {
    problems.push(`the manifest names a student network ${studentFile} (model.student.file): drop it with the other files`);
  }
  if (bvh.length > 1) problems.push(`expected at most one training clip .bvh, got ${bvh.length}${names(bvh)}`);
  if (f32.length > 1) problems.push(`expected at most one clip features .f32, got ${f32.length}${names(f32)}`);
  if (chars.length > 1) problems.push(`expected at most one character (${CHARACTER_EXTS.join(', ')}), got ${chars.length}${names(chars)}`);
  if (problems.length) throw new ModelFileError('these files are not one model', problems);
  const used = [onnx[0], ...studentDrop, json[0], ...bvh, ...f32, ...chars];
  return {
    source,
    manifest,
    model: await onnx[0].arrayBuffer(),
    modelName: onnx[0].name,
    student: studentDrop[0] ? { bytes: await studentDrop[0].arrayBuffer(), name: studentDrop[0].name } : null,
    clipBvh: bvh[0] ? await bvh[0].text() : null,
    clipBvhName: bvh[0]?.name ?? null,
    clipFeatures: f32[0] ? new Float32Array(await f32[0].arrayBuffer()) : null,
    character: chars[0] ? { bytes: await chars[0].arrayBuffer(), name: chars[0].name } : null,
    used: used.map((f) => f.name),
    ignored: files.filter((f) => !used.includes(f)).map((f) => f.name),
  };
}

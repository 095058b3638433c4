/**
 * manifest.json, the contract between the trainer and the web app (shared/manifest.schema.json).
 *
 * parseManifest() checks a parsed JSON value against the schema (ajv) and against the cross-field
 * rules of trainer/learn/manifest.py that the schema cannot express; every problem is one sentence that
 * names the field and both values. checkModelIO() compares the manifest with what the loaded
 * ONNX model says about its inputs and outputs.
 */
import Ajv2020, { type ErrorObject } from 'ajv/dist/2020';
import schema from '../../../shared/manifest.schema.json';
import limits from '../../../shared/limits.json';

/** Largest batch x frames x channels one network call may take (shared/limits.json, as the trainer's
 *  sample command caps it): the sampler keeps a few float32 copies, ONNX Runtime its activations. */
export const MAX_VALUES: number = limits.max_values;

/** Why a network call of B x L frames x C channels is too large for MAX_VALUES, or null when it fits. */
export function sizeProblem(what: string, B: number, L: number, C: number): string | null {
  const values = B * L * C;
  if (values <= MAX_VALUES) return null;
  return `${what}: ${B} x ${L} frames x ${C} channels = ${(values / 1e6).toFixed(1)} million values, ` +
    `more than the ${MAX_VALUES / 1e6} million the app works with`;
}

/** Frames of the warm-up after loading: 10 s of motion, at least min_frames, within the size cap
 *  for one variation; 0 (no warm-up) when not even min_frames fit. */
export function warmUpFrames(m: Pick<Manifest, 'frame_time' | 'model' | 'features'>): number {
  const L = Math.min(Math.max(m.model.min_frames, Math.round(10 / m.frame_time)), Math.floor(MAX_VALUES / m.features.num_channels));
  return L >= m.model.min_frames ? L : 0;
}

/** Feature channels per slice kind; rotations take the representation's (trainer.motion.features). */
const SLICE_SIZES: Record<string, number> = { root_height: 1, root_velocity: 2, yaw_rate: 1, position: 3, contact: 1 };
const REPRESENTATION_SIZE: Record<string, number> = { '6d': 6, quaternion: 4, euler: 3 };
const ROOT_KINDS = ['root_height', 'root_velocity', 'yaw_rate', 'root_rotation'];

export type Vec3 = [number, number, number];
export type ChannelName = 'Xposition' | 'Yposition' | 'Zposition' | 'Xrotation' | 'Yrotation' | 'Zrotation';
export type SliceKind = 'root_height' | 'root_velocity' | 'yaw_rate' | 'root_rotation' | 'rotation' | 'position' | 'contact';

/** The BVH hierarchy as flat arrays in file order (a parent before its child). */
export interface Skeleton {
  names: string[];
  /** -1 for the root (joint 0). */
  parents: number[];
  /** (J, 3) OFFSET of each joint, file units. */
  offsets: number[][];
  /** Per joint, channel names in file order; the rotation channels' order is the Euler order. */
  channels: ChannelName[][];
  /** End Sites in joint order. */
  end_sites: { parent: number; offset: number[] }[];
}

/** A named run of feature channels [offset, offset + size). */
export interface FeatureSlice {
  name: string;
  kind: SliceKind;
  offset: number;
  size: number;
  joint: number | null;
}

export interface Features {
  representation: '6d' | 'quaternion' | 'euler';
  root_encoding: 'heading' | 'world';
  /** 1: Y is up; 2: Z is up. */
  up_axis: 1 | 2;
  heading_axis: number[];
  slices: FeatureSlice[];
  /** [joint, axis, value] position channels that never change; restored on decode. */
  static_positions: number[][];
  ground_height: number;
  contact_threshold: number;
  num_channels: number;
}

export interface TensorInfo {
  name: string;
  dtype: 'float32';
  shape: (number | string)[];
}

export interface Manifest {
  format: 'herd-manifest';
  version: 1;
  name: string;
  skeleton: Skeleton;
  /** Seconds per frame of the training data and of every generated motion. */
  frame_time: number;
  source_frame_time?: number;
  features: Features;
  /** The network sees (x - mean) / std per channel, (C) each. */
  normalization: { mean: number[]; std: number[] };
  /** Root state of the training clip's first frame; yaw in radians about the up axis. */
  start: { position: number[]; yaw: number };
  diffusion: {
    schedule: 'cosine' | 'linear';
    timesteps: number;
    prediction: 'x0';
    cosine_s?: number;
    max_beta?: number;
    beta_start?: number;
    beta_end?: number;
  };
  model: {
    file: string;
    inputs: TensorInfo[];
    outputs: TensorInfo[];
    receptive_field: number;
    min_frames: number;
    parameters: number;
    opset: number;
    timestep_input?: string;
    /** A few-step student (trainer/learn/distill.py): a second ONNX file of the folder, sampled with
     *  respaced DDIM over exactly `steps` steps when sampling.sampler is 'distilled'. */
    student?: { file: string; steps: number; substeps?: number };
  };
  training: {
    source_file: string;
    clip_frames: number;
    config: Record<string, unknown>;
    date: string;
    steps?: number;
    seconds?: number;
    final_loss?: number;
    /** What the variety calibration measured (trainer/learn/calibrate_variety.py), per candidate variety:
     *  [variety, coverage of its samples' kept takes (share of the clip's 1-s windows), smoothing sigma]
     *  and [variety, their skate ratio with the feet locked, null where the lock found no feet]. */
    variety_calibration?: { variety_coverage?: number[][]; variety_skate?: (number | null)[][]; feet?: number; [key: string]: unknown };
    [key: string]: unknown;
  };
  /** variety: the calibrated default (trainer/learn/calibrate_variety.py), absent = 1. sampler and
   *  steps: the calibrated default sampler and its step count (trainer/learn/calibrate_steps.py),
   *  absent = 'ddim' and 50; 'distilled': DDIM with model.student's network over its steps. */
  sampling?: {
    steps?: number; sampler?: 'dpmpp2m' | 'ddim' | 'distilled'; eta?: number; smoothing?: number; smoothing_by_variety?: number[][]; variety?: number;
    /** Takes per motion (core/takes.ts), written with the variety calibrated on the kept takes; absent = 1. */
    takes?: number;
    /** Only with sampler 'distilled': the sampler and steps on the model's own network (the step calibration's choice). */
    solver?: { sampler: 'dpmpp2m' | 'ddim'; steps: number };
  };
  /** The training clip as the model saw it: its BVH and its normalized (C, clip_frames) float32 features. */
  clip?: { bvh: string; features: string };
}

export class ManifestError extends Error {
  problems: string[];
  constructor(source: string, problems: string[]) {
    super(`${source}: ` + problems.join('; '));
    this.name = 'ManifestError';
    this.problems = problems;
  }
}

let validator: ReturnType<Ajv2020['compile']> | null = null;

function schemaValidator(): ReturnType<Ajv2020['compile']> {
  if (!validator) {
    const ajv = new Ajv2020({ allErrors: true, allowUnionTypes: true });
    validator = ajv.compile(schema);
  }
  return validator;
}

/** JSON path of an ajv error as "a/b/0", or "(top level)". */
function where(e: ErrorObject): string {
  const p = e.instancePath.replace(/^\//, '').replace(/~1/g, '/').replace(/~0/g, '~');
  return p || '(top level)';
}

function show(v: unknown): string {
  const s = JSON.stringify(v);
  return s === undefined ? String(v) : s.length > 60 ? s.slice(0, 57) + '...' : s;
}

function valueAt(root: unknown, path: string): unknown {
  let v: unknown = root;
  for (const key of path.split('/').slice(1)) {
    if (v === null || typeof v !== 'object') return undefined;
    v = (v as Record<string, unknown>)[key.replace(/~1/g, '/').replace(/~0/g, '~')];
  }
  return v;
}

/** One plain sentence per schema error, naming the field, its value and what was expected. */
function schemaProblem(e: ErrorObject, root: unknown): string {
  const at = where(e);
  const value = show(valueAt(root, e.instancePath));
  const p = e.params as Record<string, unknown>;
  switch (e.keyword) {
    case 'required':
      return `${at === '(top level)' ? '' : at + '/'}${p.missingProperty}: is missing; it is a required field`;
    case 'additionalProperties':
      return `${at}: has the field ${show(p.additionalProperty)}, which the schema does not allow`;
    case 'type':
      return `${at}: is ${value}, expected a value of type ${p.type}`;
    case 'const':
      return `${at}: is ${value}, expected ${show(p.allowedValue)}`;
    case 'enum':
      return `${at}: is ${value}, expected one of ${(p.allowedValues as unknown[]).map(show).join(', ')}`;
    case 'minimum': case 'maximum': case 'exclusiveMinimum': case 'exclusiveMaximum':
      return `${at}: is ${value}, expected a number ${p.comparison} ${p.limit}`;
    case 'minItems':
      return `${at}: has ${(valueAt(root, e.instancePath) as unknown[]).length} items, expected at least ${p.limit}`;
    case 'maxItems':
      return `${at}: has ${(valueAt(root, e.instancePath) as unknown[]).length} items, expected at most ${p.limit}`;
    case 'minLength':
      return `${at}: is ${value}, expected at least ${p.limit} characters`;
    default:
      return `${at}: is ${value}, which ${e.message ?? 'breaks the schema'}`;
  }
}

/** The cross-field rules of trainer/learn/manifest.py manifest_problems, for a schema-valid manifest. */
function crossFieldProblems(m: Manifest): string[] {
  const problems: string[] = [];
  const sk = m.skeleton, ft = m.features;
  const J = sk.names.length;
  for (const key of ['parents', 'offsets', 'channels'] as const) {
    if (sk[key].length !== J) problems.push(`skeleton/${key}: has ${sk[key].length} entries, skeleton/names has ${J}`);
  }
  sk.parents.forEach((p, j) => {
    if ((j === 0) !== (p === -1) || p >= j) {
      problems.push(`skeleton/parents/${j}: is ${p}; the root must be joint 0 with parent -1 and every parent must come before its child`);
    }
  });
  sk.end_sites.forEach((e, i) => {
    if (e.parent >= J) problems.push(`skeleton/end_sites/${i}/parent: is ${e.parent}, the skeleton has ${J} joints`);
  });
  const C = ft.num_channels;
  let off = 0;
  ft.slices.forEach((s, i) => {
    if (s.offset !== off) problems.push(`features/slices/${i} (${s.name}): offset is ${s.offset}, the slices before it end at ${off}`);
    off = s.offset + s.size;
    if (s.joint !== null && s.joint >= J) problems.push(`features/slices/${i} (${s.name}): joint is ${s.joint}, the skeleton has ${J} joints`);
    else if (!ROOT_KINDS.includes(s.kind) && !((s.joint ?? 0) >= 1)) {
      problems.push(`features/slices/${i} (${s.name}): joint is ${s.joint}, a ${s.kind} slice needs a joint from 1 to ${J - 1}`);
    }
    const size = SLICE_SIZES[s.kind] ?? REPRESENTATION_SIZE[ft.representation];
    if (s.size !== size) {
      problems.push(`features/slices/${i} (${s.name}): size is ${s.size}, a ${s.kind} slice of representation ${ft.representation} has ${size}`);
    }
  });
  ft.static_positions.forEach(([j, a], i) => {
    if (!(Number.isInteger(j) && j >= 1 && j < J && [0, 1, 2].includes(a))) {
      problems.push(`features/static_positions/${i}: is joint ${j}, axis ${a}; expected a joint from 1 to ${J - 1} and an axis 0, 1 or 2`);
    }
  });
  if (off !== C) problems.push(`features/num_channels: is ${C}, the slices add up to ${off}`);
  for (const key of ['mean', 'std'] as const) {
    const n = m.normalization[key].length;
    if (n !== C) problems.push(`normalization/${key}: has ${n} values, features/num_channels is ${C}`);
  }
  for (const io of [...m.model.inputs.slice(0, 1), ...m.model.outputs]) {
    if (io.shape.length !== 3 || io.shape[1] !== C) {
      problems.push(`model/${io.name}: shape is ${JSON.stringify(io.shape)}, expected ["B", ${C}, "T"] for ${C} feature channels`);
    }
  }
  for (const key of ['mean', 'std'] as const) {
    const values = m.normalization[key];
    const bad = values.flatMap((v, k) => (Number.isFinite(v) && (key === 'mean' || v > 0) ? [] : [k]));
    if (bad.length) {
      problems.push(`normalization/${key}/${bad[0]}: is ${values[bad[0]]}, expected a finite number${key === 'std' ? ' > 0' : ''} (${bad.length} such values)`);
    }
  }
  const steps = m.sampling?.steps;
  if (steps !== undefined && steps > m.diffusion.timesteps) {
    problems.push(`sampling/steps: is ${steps}, diffusion/timesteps is ${m.diffusion.timesteps}; DDIM takes at most T steps`);
  }
  const student = m.model.student, sampler = m.sampling?.sampler;
  if (student && student.file === m.model.file) {
    problems.push(`model/student/file: is ${JSON.stringify(student.file)}, the same file as model/file; the student is a second network`);
  }
  if (sampler === 'distilled' && !student) {
    problems.push('sampling/sampler: is "distilled", but model/student names no student network');
  } else if (sampler === 'distilled' && student && steps !== student.steps) {
    problems.push(`sampling/steps: is ${steps}, model/student/steps is ${student.steps}; the distilled sampler runs the steps its student was trained for`);
  }
  if (m.sampling?.solver && sampler !== 'distilled') {
    problems.push(`sampling/solver: is given with sampling/sampler ${JSON.stringify(sampler ?? 'ddim')}; it is what a distilled folder samples with without its student, so it needs sampler "distilled"`);
  }
  if (student && student.steps > m.diffusion.timesteps) {
    problems.push(`model/student/steps: is ${student.steps}, diffusion/timesteps is ${m.diffusion.timesteps}`);
  }
  const table = m.sampling?.smoothing_by_variety ?? [];
  for (let i = 1; i < table.length; i++) {
    if (!(table[i][0] > table[i - 1][0])) {
      problems.push(`sampling/smoothing_by_variety/${i}: variety ${table[i][0]} after ${table[i - 1][0]}; expected rising varieties`);
      break;
    }
  }
  const needed: SliceKind[] = ['root_height', 'root_velocity', 'root_rotation'];
  if (ft.root_encoding === 'heading') needed.push('yaw_rate');
  for (const kind of needed) {
    if (!ft.slices.some((s) => s.kind === kind)) {
      problems.push(`features/slices: has no ${kind} slice, which root_encoding ${JSON.stringify(ft.root_encoding)} needs to decode`);
    }
  }
  return problems;
}

/** What the variety calibration measured at variety v (0..1; matched to a candidate to the percent,
 *  as the slider sets it), or null where the manifest has no such candidate: the coverage of its
 *  samples (share of the clip's 1-s windows) and their locked skate ratio (foot sliding over the
 *  clip's; null where not measured or no feet were found). */
export function varietyMeasured(m: Pick<Manifest, 'training'>, v: number): { coverage: number; skate: number | null } | null {
  const rec = m.training.variety_calibration;
  const at = (rows: unknown) => (Array.isArray(rows) ? rows : []).find(
    (r): r is unknown[] => Array.isArray(r) && typeof r[0] === 'number' && Math.round(r[0] * 100) === Math.round(v * 100));
  const cov = at(rec?.variety_coverage)?.[1], skate = at(rec?.variety_skate)?.[1];
  if (typeof cov !== 'number') return null;
  return { coverage: cov, skate: typeof skate === 'number' ? skate : null };
}

/** Every way `json` breaks the schema or the cross-field rules, as plain sentences. */
export function manifestProblems(json: unknown): string[] {
  const validate = schemaValidator();
  if (!validate(json)) {
    return (validate.errors ?? []).map((e) => schemaProblem(e, json));
  }
  return crossFieldProblems(json as Manifest);
}

/** A checked Manifest, or ManifestError listing every problem. `source` names the file in messages. */
export function parseManifest(json: unknown, source = 'manifest.json'): Manifest {
  const problems = manifestProblems(json);
  if (problems.length) throw new ManifestError(source, problems);
  return json as Manifest;
}

/**
 * Mismatches between the ONNX model's own metadata and the manifest, as sentences (empty when
 * they agree). inputShapes: per model input its dims, numbers or symbolic names, when known.
 */
export function checkModelIO(m: Manifest, inputNames: string[], outputNames: string[], inputShapes?: (number | string)[][]): string[] {
  const out: string[] = [];
  const want = m.model.inputs.map((t) => t.name);
  const wantOut = m.model.outputs.map((t) => t.name);
  const list = (a: string[]) => (a.length ? a.join(', ') : '(none)');
  if (want.join('\u0000') !== inputNames.join('\u0000')) {
    out.push(`the manifest names the model inputs ${list(want)}, the model's are ${list(inputNames)}`);
  }
  if (wantOut.join('\u0000') !== outputNames.join('\u0000')) {
    out.push(`the manifest names the model outputs ${list(wantOut)}, the model's are ${list(outputNames)}`);
  }
  if (inputShapes) {
    const C = m.features.num_channels;
    m.model.inputs.forEach((t, n) => {
      const i = inputNames.indexOf(t.name);
      if (i < 0 || !inputShapes[i]) return;
      const shape = inputShapes[i];
      if (shape.length !== t.shape.length) {
        out.push(`the manifest says input ${t.name} has ${t.shape.length} dimensions ${JSON.stringify(t.shape)}, the model's has ${shape.length} ${JSON.stringify(shape)}`);
        return;
      }
      if (n === 0 && typeof shape[1] === 'number' && shape[1] !== C) {
        out.push(`the manifest says ${C} feature channels, the model's input ${t.name} has ${shape[1]}`);
      }
      t.shape.forEach((d, k) => {
        if (n === 0 && k === 1) return;
        if (typeof d === 'number' && typeof shape[k] === 'number' && d !== shape[k]) {
          out.push(`the manifest says dimension ${k} of input ${t.name} is ${d}, the model's is ${shape[k]}`);
        }
      });
    });
  }
  return out;
}

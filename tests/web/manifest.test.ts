import { describe, expect, it } from 'vitest';
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { MAX_VALUES, checkModelIO, ManifestError, manifestProblems, parseManifest, sizeProblem, varietyMeasured, warmUpFrames, type Manifest } from '../../web/src/core';
import { ROOT, goldenSuite } from './util';

/** A small valid manifest: a root and one joint, 6D heading features, C = 16. */
function baseManifest(): any {
  const C = 16;
  const slices = [
    { name: 'root_height', kind: 'root_height', offset: 0, size: 1, joint: 0 },
    { name: 'root_velocity', kind: 'root_velocity', offset: 1, size: 2, joint: 0 },
    { name: 'yaw_rate', kind: 'yaw_rate', offset: 3, size: 1, joint: 0 },
    { name: 'root_rotation', kind: 'root_rotation', offset: 4, size: 6, joint: 0 },
    { name: 'rotation:Leg', kind: 'rotation', offset: 10, size: 6, joint: 1 },
  ];
  return {
    format: 'herd-manifest', version: 1, name: 'two',
    skeleton: {
      names: ['Hips', 'Leg'], parents: [-1, 0], offsets: [[0, 0, 0], [0, -5, 0]],
      channels: [['Xposition', 'Yposition', 'Zposition', 'Zrotation', 'Xrotation', 'Yrotation'], ['Zrotation', 'Xrotation', 'Yrotation']],
      end_sites: [{ parent: 1, offset: [0, -5, 0] }],
    },
    frame_time: 1 / 30,
    features: {
      representation: '6d', root_encoding: 'heading', up_axis: 1, heading_axis: [0, 0, 1], slices,
      static_positions: [], ground_height: 0, contact_threshold: 0, num_channels: C,
    },
    normalization: { mean: new Array(C).fill(0), std: new Array(C).fill(1) },
    start: { position: [0, 10, 0], yaw: 0 },
    diffusion: { schedule: 'cosine', timesteps: 1000, prediction: 'x0', cosine_s: 0.008, max_beta: 0.999 },
    model: {
      file: 'model.onnx',
      inputs: [{ name: 'x', dtype: 'float32', shape: ['B', C, 'T'] }, { name: 't', dtype: 'float32', shape: ['B'] }],
      outputs: [{ name: 'x0', dtype: 'float32', shape: ['B', C, 'T'] }],
      receptive_field: 9, min_frames: 4, parameters: 1000, opset: 18,
    },
    training: { source_file: 'two.bvh', clip_frames: 100, config: {}, date: '2026-01-01T00:00:00+00:00' },
  };
}

function problemsOf(json: unknown): string[] {
  try {
    parseManifest(json, 'models/two/manifest.json');
  } catch (e) {
    expect(e).toBeInstanceOf(ManifestError);
    expect((e as Error).message.startsWith('models/two/manifest.json: ')).toBe(true);
    return (e as ManifestError).problems;
  }
  throw new Error('parseManifest accepted an invalid manifest');
}

describe('manifest: parseManifest', () => {
  it('accepts a valid manifest and returns it typed', () => {
    const m: Manifest = parseManifest(baseManifest());
    expect(m.features.num_channels).toBe(16);
  });

  it('wrong num_channels: names the field, its value and the slices total', () => {
    const m = baseManifest();
    m.features.num_channels = 250;
    const p = problemsOf(m);
    expect(p).toContain('features/num_channels: is 250, the slices add up to 16');
    expect(p).toContain('normalization/mean: has 16 values, features/num_channels is 250');
    expect(p.some((s) => s.startsWith('model/x: shape is ["B",16,"T"]') && s.includes('250 feature channels'))).toBe(true);
  });

  it('a missing field is named', () => {
    const m = baseManifest();
    delete m.skeleton;
    expect(problemsOf(m)).toEqual(['skeleton: is missing; it is a required field']);
    const m2 = baseManifest();
    delete m2.features.ground_height;
    expect(problemsOf(m2)).toEqual(['features/ground_height: is missing; it is a required field']);
  });

  it('wrong mean length: both lengths', () => {
    const m = baseManifest();
    m.normalization.mean.push(0, 0);
    expect(problemsOf(m)).toEqual(['normalization/mean: has 18 values, features/num_channels is 16']);
  });

  it('schema errors name the field and both values', () => {
    const m = baseManifest();
    m.diffusion.schedule = 'sigmoid';
    m.frame_time = -1;
    m.features.up_axis = 0;
    m.extra = 1;
    const p = problemsOf(m);
    expect(p).toContain('diffusion/schedule: is "sigmoid", expected one of "cosine", "linear"');
    expect(p).toContain('frame_time: is -1, expected a number > 0');
    expect(p).toContain('features/up_axis: is 0, expected one of 1, 2');
    expect(p).toContain('(top level): has the field "extra", which the schema does not allow');
  });

  it('cross-field rules: slices contiguous, joints in range, parents order, model shape', () => {
    const m = baseManifest();
    m.features.slices[2].offset = 4;
    m.features.slices[4].joint = 7;
    m.skeleton.parents = [-1, 1];
    m.model.outputs[0].shape = ['B', 'T'];
    const p = problemsOf(m);
    expect(p).toContain('features/slices/2 (yaw_rate): offset is 4, the slices before it end at 3');
    expect(p).toContain('features/slices/4 (rotation:Leg): joint is 7, the skeleton has 2 joints');
    expect(p.some((s) => s.startsWith('skeleton/parents/1: is 1;'))).toBe(true);
    expect(p).toContain('model/x0: shape is ["B","T"], expected ["B", 16, "T"] for 16 feature channels');
  });

  it('the smoothing per variety: rising varieties, each within 0..1', () => {
    const m = baseManifest();
    m.sampling = { smoothing: 1, smoothing_by_variety: [[0.9, 1], [0.5, 0]] };
    expect(problemsOf(m)).toContain('sampling/smoothing_by_variety/1: variety 0.5 after 0.9; expected rising varieties');
    m.sampling.smoothing_by_variety = [[1.5, 1]];
    expect(problemsOf(m).some((s) => s.startsWith('sampling/smoothing_by_variety/0/0'))).toBe(true);
    m.sampling.smoothing_by_variety = [[0.5, 0], [1, 2]];
    expect(parseManifest(m).sampling?.smoothing_by_variety).toEqual([[0.5, 0], [1, 2]]);
  });

  it('the distilled student: named, a second file, run with its own steps', () => {
    const m = baseManifest();
    m.model.student = { file: 'student.onnx', steps: 8, substeps: 6 };
    m.sampling = { sampler: 'distilled', steps: 8 };
    expect(parseManifest(m).model.student).toEqual({ file: 'student.onnx', steps: 8, substeps: 6 });
    m.sampling.solver = { sampler: 'dpmpp2m', steps: 15 };
    expect(parseManifest(m).sampling?.solver).toEqual({ sampler: 'dpmpp2m', steps: 15 });
    m.sampling.sampler = 'dpmpp2m';
    expect(problemsOf(m)).toContain('sampling/solver: is given with sampling/sampler "dpmpp2m"; it is what a distilled folder samples with without its student, so it needs sampler "distilled"');
    m.sampling.sampler = 'distilled';
    delete m.sampling.solver;
    m.sampling.steps = 6;
    expect(problemsOf(m)).toContain('sampling/steps: is 6, model/student/steps is 8; the distilled sampler runs the steps its student was trained for');
    m.model.student.file = m.model.file;
    expect(problemsOf(m)).toContain(`model/student/file: is "${m.model.file}", the same file as model/file; the student is a second network`);
    delete m.model.student;
    expect(problemsOf(m)).toContain('sampling/sampler: is "distilled", but model/student names no student network');
    m.model.student = { file: 'student.onnx' };
    expect(problemsOf(m).some((s) => s.startsWith('model/student') && s.includes('steps'))).toBe(true);
  });

  it('not an object at all', () => {
    expect(problemsOf('hello')).toEqual(['(top level): is "hello", expected a value of type object']);
  });
});

describe('manifest: checkModelIO', () => {
  const m = parseManifest(baseManifest());
  it('no problems when the model agrees', () => {
    expect(checkModelIO(m, ['x', 't'], ['x0'], [['B', 16, 'T'], ['B']])).toEqual([]);
    expect(checkModelIO(m, ['x', 't'], ['x0'])).toEqual([]);
  });
  it('channel count mismatch', () => {
    expect(checkModelIO(m, ['x', 't'], ['x0'], [['B', 250, 'T'], ['B']]))
      .toEqual(["the manifest says 16 feature channels, the model's input x has 250"]);
  });
  it('names and ranks', () => {
    const p = checkModelIO(m, ['x', 'timestep'], ['out'], [['B', 16, 'T', 1], ['B']]);
    expect(p).toContain("the manifest names the model inputs x, t, the model's are x, timestep");
    expect(p).toContain("the manifest names the model outputs x0, the model's are out");
    expect(p).toContain('the manifest says input x has 3 dimensions ["B",16,"T"], the model\'s has 4 ["B",16,"T",1]');
  });
});

goldenSuite('tiny/manifest.json', (doc) => {
  it('the trainer-written manifest passes every check', () => {
    expect(() => parseManifest(doc, 'shared/vectors/tiny/manifest.json')).not.toThrow();
  });
});

/** tests/hostile-manifests.json: the edits tests/python/test_manifest.py applies too. */
const HOSTILE: { name: string; edits: [string, unknown][]; field: string }[] =
  JSON.parse(readFileSync(resolve(ROOT, 'tests', 'hostile-manifests.json'), 'utf8')).cases;

function applyEdits(m: any, edits: [string, unknown][]): any {
  for (const [path, value] of edits) {
    const keys = path.split('/');
    const last = keys.pop()!;
    let node = m;
    for (const k of keys) node = node[k];
    if (last === '-') node.push(value);
    else node[last] = value;
  }
  return m;
}

goldenSuite('tiny/manifest.json', (doc) => {
  describe('hostile manifests are refused naming the field, as in Python', () => {
    for (const c of HOSTILE) {
      it(c.name, () => {
        const problems = manifestProblems(applyEdits(structuredClone(doc), c.edits));
        expect(problems.some((p) => p.startsWith(c.field)), problems.join('\n')).toBe(true);
      });
    }
  });
});

describe('manifest: the size cap', () => {
  it('is shared/limits.json, the trainer\'s too', () => {
    const limits = JSON.parse(readFileSync(resolve(ROOT, 'shared', 'limits.json'), 'utf8'));
    expect(MAX_VALUES).toBe(limits.max_values);
    expect(MAX_VALUES).toBe(8e6);
  });
  it('sizeProblem names the call and its sizes past the cap, null within it', () => {
    expect(sizeProblem('a generation', 10, 1000, 800)).toBeNull();
    expect(sizeProblem('a generation', 10, 1000 + 2 * 2048, 800))
      .toBe('a generation: 10 x 5096 frames x 800 channels = 40.8 million values, more than the 8 million the app works with');
  });
});

describe('manifest: the warm-up goes through the size cap', () => {
  const m = (C: number, min: number, ft = 1 / 30) => ({ frame_time: ft, model: { min_frames: min }, features: { num_channels: C } } as any);
  it('10 s of motion when it fits, min_frames at least', () => {
    expect(warmUpFrames(m(16, 4))).toBe(300);
    expect(warmUpFrames(m(16, 400))).toBe(400);
    expect(warmUpFrames(m(16, 4, 10))).toBe(4); // 0.1 fps: 1 frame of 10 s, raised to min_frames
  });
  it('shorter for a wide skeleton, none when min_frames do not fit', () => {
    expect(warmUpFrames(m(60000, 7))).toBe(133); // floor(8e6 / 60000), not 300
    expect(warmUpFrames(m(6004, 4096))).toBe(0);
  });
});

describe('manifest: varietyMeasured', () => {
  const training = (variety_calibration?: unknown) => ({ training: { source_file: 'a.bvh', clip_frames: 60, config: {}, date: '', variety_calibration } as Manifest['training'] });
  const rec = { variety_coverage: [[1.0, 0.46, 1.5], [0.98, 0.867, 2.5], [0.95, 0.946, 2]], variety_skate: [[1.0, 1.8], [0.98, 1.84], [0.95, null]] };

  it('reads the calibration\'s coverage and locked skate at a candidate, matched to the percent', () => {
    expect(varietyMeasured(training(rec), 0.98)).toEqual({ coverage: 0.867, skate: 1.84 });
    expect(varietyMeasured(training(rec), 98 / 100)).toEqual({ coverage: 0.867, skate: 1.84 });
    expect(varietyMeasured(training(rec), 1)).toEqual({ coverage: 0.46, skate: 1.8 });
  });
  it('no feet found, or a calibration from before the feet: the coverage alone', () => {
    expect(varietyMeasured(training(rec), 0.95)).toEqual({ coverage: 0.946, skate: null });
    expect(varietyMeasured(training({ variety_coverage: rec.variety_coverage }), 0.98)).toEqual({ coverage: 0.867, skate: null });
  });
  it('a variety it did not try, no record, or a malformed one: null', () => {
    expect(varietyMeasured(training(rec), 0.5)).toBeNull();
    expect(varietyMeasured(training(), 0.98)).toBeNull();
    expect(varietyMeasured(training({ variety_coverage: 'no' }), 0.98)).toBeNull();
    expect(varietyMeasured(training({ variety_coverage: [[0.98, 'x']] }), 0.98)).toBeNull();
  });
  it('the bundled spider\'s manifest has both at its calibrated default', () => {
    const m = JSON.parse(readFileSync(resolve(ROOT, 'web/public/models/spider/manifest.json'), 'utf8')) as Manifest;
    const got = varietyMeasured(m, m.sampling!.variety!);
    expect(got?.coverage).toBeGreaterThan(0);
    expect(got?.skate).toBeGreaterThan(0);
  });
});

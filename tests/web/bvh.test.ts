import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import {
  BVHError, channelsFromPose, decode, fmtExact, fmtNumber, localPoseFromBvh, parseBvh, posePositions, writeBvh,
  type Manifest,
} from '../../web/src/core';
import { BVH_DIR, expectClose, flat, goldenSuite } from './util';

/** The corpus of ../shared/bvh/README.md: path, joints, End Sites, frames, fps. */
const CORPUS: [string, number, number, number, number][] = [
  ['ganimator/Crab-dance-long.bvh', 56, 11, 384, 30],
  ['ganimator/idle1.bvh', 40, 11, 201, 30],
  ['Anytop/Chicken_IdlePecking.bvh', 41, 13, 201, 30],
  ['Anytop/Chicken_TPOSE.bvh', 41, 13, 3, 30],
  ['ganimator/Gangnam-Style.bvh', 67, 15, 742, 60],
  ['ganimator/normal.bvh', 31, 7, 360, 120],
  ['ganimator/08_01_trimmed.bvh', 43, 14, 268, 120],
  ['ganimator/walking.bvh', 65, 13, 31, 30],
  ['Bandai-Namco-Research-Motiondataset/dataset-1_kick_normal_001.bvh', 22, 5, 358, 30],
  ['BVH-Examples/walk-cycle.bvh', 19, 5, 42, 24],
  ['bvhio/example.bvh', 18, 5, 2, 30],
  ['fairmotion/sinusoidal.bvh', 4, 0, 120, 60],
  ['ManipNet/cup1.bvh', 1, 1, 4000, 120],
  ['ganimator/traj-example.bvh', 24, 5, 600, 1],
  ['bvh-python/test_freebvh.bvh', 55, 15, 69, 30],
  ['AnimatedDrawings/zombie.bvh', 27, 7, 779, 30],
];

const readBvh = (rel: string) => readFileSync(resolve(BVH_DIR, rel), 'latin1');

/** Largest distance of any joint or End Site between two (F, N, 3) position arrays. */
function maxDistance(a: Float64Array, b: Float64Array): number {
  let m = 0;
  for (let i = 0; i < a.length; i += 3) m = Math.max(m, Math.hypot(a[i] - b[i], a[i + 1] - b[i + 1], a[i + 2] - b[i + 2]));
  return m;
}

/** Diagonal of the bounding box of (F, N, 3) positions. */
function extent(p: Float64Array): number {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < p.length; i++) { lo[i % 3] = Math.min(lo[i % 3], p[i]); hi[i % 3] = Math.max(hi[i % 3], p[i]); }
  return Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
}

describe('bvh: the real corpus (../shared/bvh)', () => {
  for (const [rel, joints, ends, frames, fps] of CORPUS) {
    it(`${rel}: parses, and writing then re-reading keeps the hierarchy and every position`, () => {
      const p = parseBvh(readBvh(rel), rel);
      expect([p.skeleton.names.length, p.skeleton.end_sites.length, p.frames]).toEqual([joints, ends, frames]);
      expect(Math.abs(1 / p.frameTime - fps)).toBeLessThan(0.01 * fps);
      expect(p.data.length).toBe(p.frames * p.channels);
      const pose = localPoseFromBvh(p.skeleton, p.data, p.frames);
      const text = writeBvh(p.skeleton, pose, p.frameTime);
      const q = parseBvh(text, 'written.bvh');
      expect(JSON.stringify(q.skeleton)).toBe(JSON.stringify(p.skeleton)); // -0 offsets are written as 0
      expect(q.frameTime).toBe(p.frameTime);
      const before = posePositions(p.skeleton, pose);
      const after = posePositions(q.skeleton, localPoseFromBvh(q.skeleton, q.data, q.frames));
      // Six decimals of degrees move a joint by ~1e-7 of the body size per joint of the chain.
      expect(maxDistance(before, after)).toBeLessThan(1e-5 * Math.max(1, extent(before)));
    });
  }

  it('CRLF and LF text parse the same', () => {
    const text = readBvh('Anytop/Chicken_IdlePecking.bvh');
    expect(text.includes('\r\n')).toBe(true);
    const a = parseBvh(text), b = parseBvh(text.replace(/\r\n/g, '\n'));
    expect(a.skeleton).toEqual(b.skeleton);
    expect(a.data).toEqual(b.data);
  });

  it('names with colons and spaces survive', () => {
    const p = parseBvh(readBvh('ganimator/Gangnam-Style.bvh'));
    expect(p.skeleton.names.some((n) => n.startsWith('mixamorig:'))).toBe(true);
  });
});

const TWO = `HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Leg
\t{
\t\tOFFSET 0 -5 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -5 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.033333
0 10 0 0 0 0 10 20 30
1 10 0 5 0 0 15 25 35
`;

function bvhError(text: string): BVHError {
  try {
    parseBvh(text, 'case.bvh');
  } catch (e) {
    expect(e).toBeInstanceOf(BVHError);
    return e as BVHError;
  }
  throw new Error('parseBvh accepted a malformed file');
}

describe('bvh: malformed files give BVHError naming source:line (the messages of trainer/motion/bvh.py)', () => {
  const cases: [string, string, string][] = [
    ['an empty file', '', "case.bvh:1: expected 'HIERARCHY' at the start of the file, found the end of the file"],
    ['a missing brace', TWO.replace('\tJOINT Leg\n\t{', '\tJOINT Leg\n'), "case.bvh:8: column 3: expected '{' after JOINT 'Leg', found 'OFFSET'"],
    ['a word in an OFFSET', TWO.replace('OFFSET 0 -5 0\n\t\tCHANNELS', 'OFFSET 0 abc 0\n\t\tCHANNELS'), "case.bvh:8: column 12: OFFSET of joint 'Leg': expected a number, found 'abc'"],
    ['a short OFFSET', TWO.replace('OFFSET 0 0 0', 'OFFSET 0 0'), "case.bvh:4: OFFSET of joint 'Hips' has 2 numbers, expected 3"],
    ['an unknown channel', TWO.replace('Xrotation Yrotation\n\t\tEnd', 'Xrot Yrotation\n\t\tEnd'), 'case.bvh:9: column 24: unknown channel name (expected one of Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation), found \'Xrot\''],
    ['two rotation channels', TWO.replace('CHANNELS 3 Zrotation Xrotation Yrotation', 'CHANNELS 3 Zrotation Xrotation Xposition'), "case.bvh:9: column 12: joint 'Leg' has 2 rotation channels; expected 0 or 3, found '3'"],
    ['a row with a value missing', TWO.replace('1 10 0 5 0 0 15 25 35', '1 10 0 5 0 0 15 25'), 'case.bvh:20: frame 2 has 8 values, expected 9 (one per channel)'],
    ['a word among the values', TWO.replace('1 10 0 5 0 0 15 25 35', '1 10 0 5 0 zz 15 25 35'), "case.bvh:20: frame 2, value 6: expected a number, found 'zz'"],
    ['nan among the values', TWO.replace('1 10 0 5 0 0 15 25 35', '1 10 0 5 0 nan 15 25 35'), "case.bvh:20: frame 2, value 6: expected a finite number, found 'nan'"],
    ['a truncated file', TWO.replace('1 10 0 5 0 0 15 25 35\n', ''), "case.bvh:19: expected 2 frames as 'Frames:' says, the data ends after 1 (truncated file?)"],
    ['extra frames', TWO + '2 10 0 5 0 0 15 25 35\n', "case.bvh:21: expected 2 frames as 'Frames:' says, found more data lines"],
    ['zero frames', TWO.replace('Frames: 2', 'Frames: 0'), "case.bvh:17: the file has zero frames (expected 'Frames:' of at least 1)"],
    ['a negative frame time', TWO.replace('Frame Time: 0.033333', 'Frame Time: -1'), "case.bvh:18: expected a positive number of seconds after 'Frame Time:', found '-1'"],
    ['no MOTION', TWO.split('MOTION')[0], 'case.bvh:15: expected MOTION after the hierarchy, found the end of the file'],
    ['an unclosed joint', TWO.replace('\t}\n}\nMOTION', '\t}\nMOTION'), "case.bvh:15: expected '}' closing joint 'Hips', found MOTION"],
    ['a second ROOT', TWO.replace('\tJOINT Leg', '\tROOT Leg'), "case.bvh:6: column 2: expected JOINT, End Site or '}' in joint 'Hips' (only one ROOT per file), found 'ROOT'"],
  ];
  for (const [what, text, message] of cases) {
    it(what, () => {
      const e = bvhError(text);
      expect(e.message).toBe(message);
      expect(e.line).toBe(Number(message.split(':')[1]));
    });
  }

  it('braces glued to names and a byte-order mark are accepted', () => {
    const p = parseBvh('\ufeff' + TWO.replace('ROOT Hips\n{', 'ROOT Hips{'));
    expect(p.skeleton.names).toEqual(['Hips', 'Leg']);
    expect(Array.from(p.data.subarray(9))).toEqual([1, 10, 0, 5, 0, 0, 15, 25, 35]);
  });
});

describe('bvh: writing', () => {
  it('numbers: six decimals rounded half to even like Python, offsets exact and shortest', () => {
    expect(fmtNumber(0.0078125)).toBe('0.007812'); // an exact tie
    expect(fmtNumber(-0.0234375)).toBe('-0.023438');
    expect(fmtNumber(1.5)).toBe('1.5');
    expect(fmtNumber(-0.0000001)).toBe('0');
    expect(fmtNumber(10)).toBe('10');
    expect(fmtNumber(123.4567894)).toBe('123.456789');
    expect([0.1, 1e-7, -2.5e-10, 1e21, 100, -0, 0.30000000000000004, 1 / 30].map(fmtExact))
      .toEqual(['0.1', '0.0000001', '-0.00000000025', '1000000000000000000000', '100', '0', '0.30000000000000004', '0.03333333333333333']);
  });

  it('keeps the hierarchy text and writes continuous Euler angles', () => {
    const p = parseBvh(TWO);
    const text = writeBvh(p.skeleton, localPoseFromBvh(p.skeleton, p.data, p.frames), p.frameTime);
    expect(text.split('MOTION')[0]).toBe(TWO.split('MOTION')[0]);
    expect(text.split('\n').slice(16)).toEqual(['Frames: 2', 'Frame Time: 0.033333', '0 10 0 0 0 0 10 20 30', '1 10 0 5 0 0 15 25 35', '']);
    // A spin about Y through +-180: the written angle keeps growing instead of wrapping.
    const spin = TWO.replace('0 10 0 0 0 0 10 20 30\n1 10 0 5 0 0 15 25 35', '0 10 0 0 0 170 0 0 0\n0 10 0 0 0 -170 0 0 0');
    const s = parseBvh(spin);
    const rows = writeBvh(s.skeleton, localPoseFromBvh(s.skeleton, s.data, s.frames), s.frameTime).trim().split('\n').slice(-2);
    expect(rows.map((r) => Number(r.split(' ')[5]))).toEqual([170, 190]);
  });

  it('refuses values it cannot write', () => {
    const p = parseBvh(TWO);
    const pose = localPoseFromBvh(p.skeleton, p.data, p.frames);
    pose.trans[0] = NaN;
    expect(() => writeBvh(p.skeleton, pose, p.frameTime)).toThrow(/non-finite value in frame 1/);
  });
});

goldenSuite('features.json', (doc) => {
  const skel = doc.skeleton as Manifest['skeleton'];
  for (const c of doc.cases as any[]) {
    it(`${c.representation}/${c.root_encoding}: the BVH of the decoded motion matches Python's`, () => {
      const L = c.x[0].length;
      const pose = decode({ skeleton: skel, features: c.features }, Float64Array.from(flat(c.x)), L);
      const text = writeBvh(skel, pose, doc.frame_time);
      const [headTs, bodyTs] = text.split('Frame Time:');
      const [headPy, bodyPy] = (c.bvh as string).split('Frame Time:');
      expect(headTs).toBe(headPy);
      const nums = (s: string) => s.trim().split(/\s+/).map(Number);
      expectClose(nums(bodyTs), nums(bodyPy), 2e-6, 'frame time and channel values');
      const back = parseBvh(text, 'ts.bvh');
      expectClose(posePositions(skel, localPoseFromBvh(back.skeleton, back.data, back.frames)), flat(c.bvh_positions), 1e-4, 'positions');
      expectClose(channelsFromPose(skel, pose), nums(bodyPy).slice(1), 1e-5, 'unrounded channels');
    });
  }
});

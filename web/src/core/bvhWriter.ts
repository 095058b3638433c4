/**
 * BVH writing, a port of trainer/motion/bvh.py write_bvh: the hierarchy exactly as given (names, order,
 * offsets and frame time as the shortest decimals that read back to the same floats, End Sites,
 * channel lists in their order), LF line ends, tab indentation, channel values with 6 decimals
 * rounded like Python's f"{v:.6f}", trailing zeros dropped. writeBvh() takes a pose and writes
 * Euler angles that are continuous over time.
 */
import { pyRepr } from './bvh';
import type { LocalPose } from './features';
import type { Skeleton } from './manifest';
import { channelsFromPose } from './motion';

/**
 * x.toFixed(digits) rounded like Python's format (exact binary value, ties to even) where
 * toFixed rounds ties away from zero. A tie needs x = m / 2^(digits+1) with m odd (so x * 10^digits
 * is exactly k + 1/2), which is cheap to test; only then are the digits looked at.
 */
export function toFixedPy(x: number, digits: number): string {
  const s = x.toFixed(digits);
  const scaled = x * 2 ** (digits + 1); // exact: a power-of-two scaling
  if (!Number.isInteger(scaled) || scaled % 2 === 0 || Math.abs(x) >= 1e21) return s;
  // A tie: toFixed went away from zero; take the even neighbour instead when that is the other one.
  const lastDigit = s.charCodeAt(s.length - 1) - 48;
  if (lastDigit % 2 === 0) return s;
  const mag = Math.abs(x);
  const down = Math.floor(mag * 10 ** digits) / 10 ** digits;
  return (x < 0 ? '-' : '') + down.toFixed(digits);
}

/** Python's f"{v:.6f}" with trailing zeros and point removed; "0" for zero and -0. */
export function fmtNumber(v: number): string {
  let s = toFixedPy(v, 6);
  if (s.includes('.')) s = s.replace(/0+$/, '').replace(/\.$/, '');
  return s === '-0' || s === '' ? '0' : s;
}

/**
 * The shortest plain decimal (no exponent) that reads back as exactly this float, like numpy's
 * format_float_positional(v, unique=True, trim="-"); "0" for zero and -0.
 */
export function fmtExact(v: number): string {
  if (v === 0) return '0';
  if (!Number.isFinite(v)) return String(v);
  // String() gives the shortest round-trip digits, as "123.45", "0.00012" or "1.2e-7" / "1e+21".
  const [mant, ex] = String(Math.abs(v)).split('e');
  const dot = mant.indexOf('.');
  const all = mant.replace('.', '');
  const fracLen = dot < 0 ? 0 : mant.length - dot - 1;
  const sig = all.replace(/^0+/, '');
  const S = sig.replace(/0+$/, '');
  const q = Number(ex ?? 0) - fracLen + (sig.length - S.length); // value = S * 10^q
  let s: string;
  if (q >= 0) s = S + '0'.repeat(q);
  else {
    const p = S.length + q;
    s = p > 0 ? S.slice(0, p) + '.' + S.slice(p) : '0.' + '0'.repeat(-p) + S;
  }
  return (v < 0 ? '-' : '') + s;
}

/** BVH text for a skeleton and its channel values (F, channels), LF line endings, tab indentation. */
export function writeBvhData(skeleton: Skeleton, data: ArrayLike<number>, frames: number, frameTime: number): string {
  const J = skeleton.names.length;
  const nchan = skeleton.channels.reduce((s, c) => s + c.length, 0);
  if (data.length !== frames * nchan) throw new Error(`motion data has ${data.length} values, expected frames * channels = ${frames} * ${nchan}`);
  for (let i = 0; i < data.length; i++) {
    if (!Number.isFinite(data[i])) throw new Error(`motion data has a non-finite value in frame ${Math.floor(i / nchan) + 1}`);
  }
  if (!(Number.isFinite(frameTime) && frameTime > 0)) throw new Error(`frame time must be a positive number of seconds, got ${frameTime}`);
  for (const name of skeleton.names) {
    if (!name.trim() || /[{}\r\n]/.test(name)) throw new Error(`joint name ${pyRepr(name)} cannot be written to BVH (empty, braces or line breaks)`);
  }
  const children: number[][] = Array.from({ length: J }, () => []);
  skeleton.parents.forEach((p, j) => { if (p >= 0) children[p].push(j); });
  const ends = new Map(skeleton.end_sites.map((e) => [e.parent, e.offset]));
  const out: string[] = ['HIERARCHY'];
  // Explicit stack (no recursion, any depth): [open?, joint, depth].
  const todo: [boolean, number, number][] = [[true, 0, 0]];
  while (todo.length) {
    const [open, j, depth] = todo.pop()!;
    const ind = '\t'.repeat(depth);
    if (open) {
      out.push(`${ind}${depth === 0 ? 'ROOT' : 'JOINT'} ${skeleton.names[j]}`, `${ind}{`);
      out.push(`${ind}\tOFFSET ${skeleton.offsets[j].map(fmtExact).join(' ')}`);
      const ch = skeleton.channels[j];
      if (ch.length || depth === 0) out.push(`${ind}\tCHANNELS ${ch.length}` + ch.map((c) => ' ' + c).join(''));
      todo.push([false, j, depth]);
      for (let c = children[j].length - 1; c >= 0; c--) todo.push([true, children[j][c], depth + 1]);
    } else {
      const e = ends.get(j);
      if (e) out.push(`${ind}\tEnd Site`, `${ind}\t{`, `${ind}\t\tOFFSET ${e.map(fmtExact).join(' ')}`, `${ind}\t}`);
      out.push(`${ind}}`);
    }
  }
  out.push('MOTION', `Frames: ${frames}`, `Frame Time: ${fmtExact(frameTime)}`);
  const row: string[] = new Array(nchan);
  for (let f = 0; f < frames; f++) {
    for (let k = 0; k < nchan; k++) row[k] = fmtNumber(data[f * nchan + k]);
    out.push(row.join(' '));
  }
  return out.join('\n') + '\n';
}

/** BVH text of a pose on `skeleton`: Euler angles continuous over time, the hierarchy exactly as given. */
export function writeBvh(skeleton: Skeleton, pose: LocalPose, frameTime: number): string {
  return writeBvhData(skeleton, channelsFromPose(skeleton, pose), pose.frames, frameTime);
}

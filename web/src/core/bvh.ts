/**
 * BVH reading for any skeleton, a port of trainer/motion/bvh.py parse_bvh.
 *
 * parseBvh() is pure and throws BVHError (and nothing else) for every malformed input, naming
 * source:line, the column or token, and what was expected, with the same messages as the Python
 * parser. Accepted: one ROOT with any number of JOINTs, End Sites, leaf JOINTs without one, 0 to
 * 6 channels per joint (0 or 3 rotation channels, any order), CRLF / LF / CR line ends, braces
 * glued to names, names with spaces or colons, channel names in any letter case. Numbers are plain
 * decimals within +-1e9; nan, inf and "1_000" are refused. Nesting depth is unlimited (no recursion).
 */
import type { ChannelName, Skeleton } from './manifest';

export const CHANNEL_NAMES: readonly ChannelName[] = ['Xposition', 'Yposition', 'Zposition', 'Xrotation', 'Yrotation', 'Zrotation'];
const CANONICAL = new Map(CHANNEL_NAMES.map((c) => [c.toLowerCase(), c]));
const MAX_CHANNELS_PER_JOINT = 6;

export const MAX_JOINTS = 10_000;
/** No offset or channel value of real motion comes near this. */
export const MAX_ABS_VALUE = 1e9;

export class BVHError extends Error {
  /** 1-based line, or 0 when the problem is not on one line. */
  line: number;
  source: string;
  reason: string;
  constructor(source: string, line: number | null, reason: string) {
    super(`${line !== null ? `${source}:${line}` : source}: ${reason}`);
    this.name = 'BVHError';
    this.source = source;
    this.line = line ?? 0;
    this.reason = reason;
  }
}

/** Python's repr() of a string, as the Python messages show tokens. */
export function pyRepr(s: string): string {
  const q = s.includes("'") && !s.includes('"') ? '"' : "'";
  let body = s.replace(/\\/g, '\\\\').replace(/\t/g, '\\t').replace(/\n/g, '\\n').replace(/\r/g, '\\r');
  if (q === "'") body = body.replace(/'/g, "\\'");
  return q + body + q;
}

/** A token for an error message, cut to 40 characters. */
function show(tok: string): string {
  return pyRepr(tok.slice(0, 40) + (tok.length > 40 ? '...' : ''));
}

/** Lines of a text whose line ends are CRLF, LF or CR (a final line end leaves an empty last line). */
export function splitLines(text: string): string[] {
  return text.replace(/\r\n/g, '\n').replace(/\r/g, '\n').split('\n');
}

/** 1-based number of the last line that has anything on it (1 for an empty text). */
function lastLine(lines: string[]): number {
  let n = lines.length;
  while (n > 1 && !lines[n - 1].trim()) n--;
  return n;
}

const NUMBER = /^[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?$/;
const DATA_CHARS = /^[0-9eE+\-.\s]*$/; // a data line made of these needs no per-token pattern check
const NON_FINITE = /^[+-]?(?:inf|infinity|nan)$/i;

/** The value of a plain decimal token within +-MAX_ABS_VALUE, else null. */
function plainNumber(tok: string): number | null {
  if (!NUMBER.test(tok)) return null;
  const v = Number(tok);
  return Math.abs(v) <= MAX_ABS_VALUE ? v : null;
}

/** Why `tok` is not an acceptable number, for an error message. */
function numberProblem(tok: string): string {
  if (NUMBER.test(tok)) return `expected a number within +-1e+09, found ${show(tok)}`;
  if (NON_FINITE.test(tok.trim())) return `expected a finite number, found ${show(tok)}`;
  return `expected a number, found ${show(tok)}`;
}

type Tok = [string, number, number]; // text, line, column (1-based)

/**
 * Whitespace- and brace-separated tokens of the HIERARCHY part, read lazily, each as (text, line,
 * column). Stops at the MOTION keyword.
 */
class Tokens {
  motion: [number, number] | null = null; // line index, column after MOTION
  private n = 0;
  private re = /[{}]|[^\s{}]+/g;
  private ahead: Tok | null = null;
  private done = false;
  constructor(public lines: string[], public source: string) {}

  private scan(): Tok | null {
    while (this.n < this.lines.length) {
      const m = this.re.exec(this.lines[this.n]);
      if (!m) { this.n++; this.re.lastIndex = 0; continue; }
      if (m[0] === 'MOTION') { this.motion = [this.n, m.index + 6]; return null; }
      return [m[0], this.n + 1, m.index + 1];
    }
    return null;
  }
  peek(): Tok | null {
    if (this.ahead === null && !this.done) {
      this.ahead = this.scan();
      this.done = this.ahead === null;
    }
    return this.ahead;
  }
  take(): Tok | null {
    const t = this.peek();
    this.ahead = null;
    return t;
  }
  /** BVHError at token `at` (default: the next one), or at the end of the hierarchy. */
  error(message: string, at?: Tok | null): BVHError {
    at = at || this.peek();
    if (!at) {
      if (this.motion) return new BVHError(this.source, this.motion[0] + 1, `${message}, found MOTION`);
      return new BVHError(this.source, lastLine(this.lines), `${message}, found the end of the file`);
    }
    return new BVHError(this.source, at[1], `column ${at[2]}: ${message}, found ${show(at[0])}`);
  }
  expect(word: string, context = ''): Tok {
    const t = this.peek();
    if (!t || t[0] !== word) throw this.error(`expected ${pyRepr(word)}${context}`);
    return this.take()!;
  }
  /** `count` numbers after `keyword`; a short list names the keyword's line. */
  numbers(count: number, what: string, keyword: Tok): number[] {
    const out: number[] = [];
    for (let i = 0; i < count; i++) {
      const t = this.peek();
      if (!t || (t[1] !== keyword[1] && plainNumber(t[0]) === null)) {
        throw new BVHError(this.source, keyword[1], `${what} has ${out.length} numbers, expected ${count}`);
      }
      const v = plainNumber(t[0]);
      if (v === null) throw new BVHError(this.source, t[1], `column ${t[2]}: ${what}: ${numberProblem(t[0])}`);
      out.push(v);
      this.take();
    }
    return out;
  }
}

const isBrace = (s: string) => '{}'.includes(s);

/** HIERARCHY ... up to MOTION -> Skeleton, with an explicit stack instead of recursion. */
function parseHierarchy(tk: Tokens): Skeleton {
  tk.expect('HIERARCHY', ' at the start of the file');
  if (tk.peek() === null || tk.peek()![0] !== 'ROOT') throw tk.error('expected ROOT');
  const names: string[] = [], parents: number[] = [], offsets: (number[] | null)[] = [];
  const channels: ChannelName[][] = [], hasChild: boolean[] = [], stack: number[] = [];
  const endSites = new Map<number, number[]>();

  const openJoint = (parent: number) => {
    const kw = tk.take()!;
    const nameToks: string[] = [];
    while (tk.peek() !== null && tk.peek()![1] === kw[1] && !isBrace(tk.peek()![0])) nameToks.push(tk.take()![0]);
    if (!nameToks.length) throw tk.error(`expected a joint name after ${kw[0]} on line ${kw[1]}`);
    if (names.length >= MAX_JOINTS) throw new BVHError(tk.source, kw[1], `more than ${MAX_JOINTS} joints`);
    names.push(nameToks.join(' '));
    parents.push(parent); offsets.push(null); channels.push([]); hasChild.push(false);
    stack.push(names.length - 1);
    tk.expect('{', ` after ${kw[0]} ${pyRepr(names[names.length - 1])}`);
  };

  openJoint(-1);
  while (stack.length) {
    const j = stack[stack.length - 1], name = pyRepr(names[j]);
    const t = tk.peek();
    if (!t) throw tk.error(`expected '}' closing joint ${name}`);
    const word = t[0];
    if (word === '}') {
      tk.take();
      if (offsets[j] === null) throw new BVHError(tk.source, t[1], `joint ${name} closes without an OFFSET`);
      stack.pop();
    } else if (word === 'OFFSET') {
      tk.take();
      if (offsets[j] !== null) throw tk.error(`expected one OFFSET in joint ${name}, this is a second`, t);
      offsets[j] = tk.numbers(3, `OFFSET of joint ${name}`, t);
    } else if (word === 'CHANNELS') {
      tk.take();
      if (channels[j].length || hasChild[j]) {
        const what = channels[j].length ? 'a second CHANNELS' : 'CHANNELS after its child joints';
        throw tk.error(`joint ${name} has ${what} (expected them once, before any child)`, t);
      }
      channels[j] = parseChannels(tk, t, name);
    } else if (word === 'JOINT') {
      if (offsets[j] === null) throw tk.error(`expected OFFSET in joint ${name} before its child joints`, t);
      hasChild[j] = true;
      openJoint(j);
    } else if (word === 'End') {
      tk.take();
      tk.expect('Site', " after 'End'");
      tk.expect('{', " after 'End Site'");
      const kw = tk.expect('OFFSET', ' inside End Site');
      if (endSites.has(j)) throw tk.error(`expected one End Site in joint ${name}, this is a second`, t);
      endSites.set(j, tk.numbers(3, `End Site OFFSET of joint ${name}`, kw));
      tk.expect('}', ' closing the End Site');
    } else if (word === 'ROOT') {
      throw tk.error(`expected JOINT, End Site or '}' in joint ${name} (only one ROOT per file)`, t);
    } else {
      throw tk.error(`expected OFFSET, CHANNELS, JOINT, End Site or '}' in joint ${name}`, t);
    }
  }
  const t = tk.peek();
  if (t) {
    const extra = t[0] === 'ROOT' ? ' (only one ROOT per file is supported)' : '';
    throw tk.error(`expected MOTION after the ROOT joint's closing '}'${extra}`);
  }
  if (!tk.motion) throw new BVHError(tk.source, lastLine(tk.lines), 'expected MOTION after the hierarchy, found the end of the file');
  return {
    names, parents, offsets: offsets as number[][], channels,
    end_sites: [...endSites.keys()].sort((a, b) => a - b).map((p) => ({ parent: p, offset: endSites.get(p)! })),
  };
}

/** CHANNELS n name1 .. name_n (the keyword already taken) -> canonical channel names. */
function parseChannels(tk: Tokens, kw: Tok, name: string): ChannelName[] {
  const ct = tk.peek();
  if (!ct || !/^[0-9]{1,2}$/.test(ct[0]) || parseInt(ct[0], 10) > MAX_CHANNELS_PER_JOINT) {
    throw tk.error(`expected a channel count from 0 to ${MAX_CHANNELS_PER_JOINT} after CHANNELS`);
  }
  tk.take();
  const count = parseInt(ct[0], 10);
  const chans: ChannelName[] = [];
  for (let i = 0; i < count; i++) {
    const c = tk.peek();
    const canon = c ? CANONICAL.get(c[0].toLowerCase()) : undefined;
    if (!c || !canon) {
      if (!c || c[1] !== kw[1]) throw new BVHError(tk.source, kw[1], `CHANNELS of joint ${name} names ${chans.length} channels, its count says ${count}`);
      throw tk.error(`unknown channel name (expected one of ${CHANNEL_NAMES.join(', ')})`, c);
    }
    if (chans.includes(canon)) throw tk.error(`expected each channel once in joint ${name}, this one is repeated`, c);
    chans.push(canon);
    tk.take();
  }
  const c = tk.peek();
  if (c && c[1] === kw[1] && CANONICAL.has(c[0].toLowerCase())) throw tk.error(`CHANNELS of joint ${name} names more channels than its count ${count}`, c);
  const nrot = chans.filter((q) => q.endsWith('rotation')).length;
  if (nrot !== 0 && nrot !== 3) throw tk.error(`joint ${name} has ${nrot} rotation channels; expected 0 or 3`, ct);
  return chans;
}

export interface ParsedBvh {
  skeleton: Skeleton;
  /** (F, channels) values exactly as in the file: positions in file units, angles in degrees. */
  data: Float64Array;
  channels: number;
  frames: number;
  /** Seconds per frame. */
  frameTime: number;
}

/** Parse BVH text. Throws BVHError (and nothing else) for every malformed input. */
export function parseBvh(text: string, source = '<bvh>'): ParsedBvh {
  if (text.startsWith('\ufeff')) text = text.slice(1);
  const lines = splitLines(text);
  const tk = new Tokens(lines, source);
  const skeleton = parseHierarchy(tk);
  const nchan = skeleton.channels.reduce((s, c) => s + c.length, 0);
  const { data, frames, frameTime } = parseMotion(lines, tk.motion!, nchan, source);
  return { skeleton, data, channels: nchan, frames, frameTime };
}

/** Skip blank lines from index n; the rest of the line after `key` and its 1-based number. */
function headerValue(lines: string[], n: number, key: string, source: string): [string, number] {
  while (n < lines.length && !lines[n].trim()) n++;
  if (n >= lines.length) throw new BVHError(source, lastLine(lines), `expected '${key}', found the end of the file`);
  const s = lines[n].trim();
  if (!s.toLowerCase().startsWith(key.toLowerCase())) throw new BVHError(source, n + 1, `expected '${key}', found ${show(s)}`);
  return [s.slice(key.length).trim(), n + 1];
}

function parseMotion(lines: string[], motion: [number, number], nchan: number, source: string): { data: Float64Array; frames: number; frameTime: number } {
  let [n] = motion;
  const after = lines[n].slice(motion[1]).trim();
  if (after) throw new BVHError(source, n + 1, `expected nothing after MOTION, found ${show(after)}`);
  if (nchan === 0) throw new BVHError(source, n + 1, 'the hierarchy declares no CHANNELS, so there is no motion to read');
  let val: string;
  [val, n] = headerValue(lines, n + 1, 'Frames:', source);
  if (!/^[0-9]+$/.test(val)) throw new BVHError(source, n, `expected a whole number of frames after 'Frames:', found ${show(val)}`);
  if (val.length > 15) throw new BVHError(source, n, `expected a frame count below 10^15 after 'Frames:', found ${show(val)}`);
  const nframes = parseInt(val, 10);
  if (nframes === 0) throw new BVHError(source, n, "the file has zero frames (expected 'Frames:' of at least 1)");
  [val, n] = headerValue(lines, n, 'Frame Time:', source);
  const frameTime = plainNumber(val);
  if (frameTime === null || frameTime <= 0) throw new BVHError(source, n, `expected a positive number of seconds after 'Frame Time:', found ${show(val)}`);
  // Never allocate more rows than the text could hold: a row of nchan numbers is at least
  // 2 * nchan - 1 characters long, on a line of its own.
  let chars = 0;
  for (let i = n; i < lines.length; i++) chars += lines[i].length;
  const data = new Float64Array(Math.min(nframes, lines.length - n, Math.floor(chars / (2 * nchan - 1)) + 1) * nchan);
  let f = 0;
  for (let i = n; i < lines.length; i++) {
    const s = lines[i].trim();
    if (!s) continue;
    if (f >= nframes) throw new BVHError(source, i + 1, `expected ${nframes} frames as 'Frames:' says, found more data lines`);
    const parts = s.split(/\s+/);
    if (parts.length !== nchan) throw new BVHError(source, i + 1, `frame ${f + 1} has ${parts.length} values, expected ${nchan} (one per channel)`);
    const fast = DATA_CHARS.test(s);
    for (let k = 0; k < nchan; k++) {
      // On a line of digits, signs, dots and e's, Number() accepts exactly the plain decimals.
      let v: number | null = fast ? Number(parts[k]) : plainNumber(parts[k]);
      if (v !== null && !(Math.abs(v) <= MAX_ABS_VALUE)) v = null;
      if (v === null) throw new BVHError(source, i + 1, `frame ${f + 1}, value ${k + 1}: ${numberProblem(parts[k])}`);
      data[f * nchan + k] = v;
    }
    f++;
  }
  if (f < nframes) throw new BVHError(source, lastLine(lines), `expected ${nframes} frames as 'Frames:' says, the data ends after ${f} (truncated file?)`);
  return { data, frames: nframes, frameTime };
}

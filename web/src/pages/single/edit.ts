/**
 * The single view's Edit panel read into one inpainting request (core/inpaint.ts, shared/DIFFUSION.md
 * "Conditioning by inpainting"): In-between (two pieces of a source with a generated gap), Extend
 * (seconds before and after a whole source), Keyframes (poses of the source pinned at output times),
 * Body parts (the picked joints kept from a source, the rest generated or taken from another
 * motion) and Path (the root walks a line, a circle or a drawn polyline, optionally through poses of a
 * source pinned on the way). Every bad field is one
 * sentence naming it (a ModelFileError, shown in the page's error panel).
 */
import {
  circle_points, clip_travel, combine_parts, context_guide, frame_of, joint_channels, keep_guide, keep_mask, line_points, merge, own_guide, path_note, path_root,
  walk_share,
} from '../../core/index';
import type { Known, Manifest, Piece } from '../../core/index';
import { ModelFileError } from '../../runtime/models';
import { $, readNumber } from '../../view/ui';

export type EditKind = 'inbetween' | 'extend' | 'keyframes' | 'parts' | 'path';
export const EDIT_KINDS: readonly EditKind[] = ['inbetween', 'extend', 'keyframes', 'parts', 'path'];
/** How an edited variation is labelled. */
export const EDIT_NAMES: Record<EditKind, string> = { inbetween: 'in-between', extend: 'extended', keyframes: 'keyframes', parts: 'parts', path: 'path' };

/** A motion an edit can keep pieces of: the training clip or a variation on the page. */
export interface EditSource {
  label: string;
  /** Normalized features (C, frames). */
  features: Float32Array;
  frames: number;
}

/** One edit, ready for the sampler, and what to show as fixed. */
export interface EditRequest {
  kind: EditKind;
  frames: number;
  /** Known values and mask of one motion (C, frames). */
  known: Known;
  /** The root's start state to decode from (a path's), or null: the origin, yaw 0. */
  start: { position: number[]; yaw: number } | null;
  /** Output times fixed, [from, to] seconds, for the timeline. */
  ranges: [number, number][];
  /** Joints whose channels alone are fixed (body parts), for highlighting; empty: whole frames. */
  joints: number[];
  /** The path's ground points (a, b), or null. */
  path: number[][] | null;
  /** The path's speed, file units per second (null without a path). */
  speed: number | null;
  /** One line for the info text. */
  summary: string;
}

/** What the edit needs besides the form. */
export interface EditContext {
  sources: EditSource[];
  /** Joints picked on the skeleton (body parts). */
  picked: number[];
  /** Points drawn on the ground (path), (a, b) each. */
  drawn: number[][];
  /** Frames of the Length field (keyframes and path; read only by them). */
  lengthFrames: () => number;
  /** The training clip's normalized features (the path's default speed and direction), or null. */
  clip: Float32Array | null;
  /** A seamless loop was asked for. */
  loop: boolean;
}

const fail = (problem: string): never => { throw new ModelFileError('', [problem]); };

function num(id: string, label: string, min = -Infinity, max = Infinity): number {
  const v = readNumber(id, label, min, max, false);
  return typeof v === 'string' ? fail(v) : v;
}

function sourceAt(ctx: EditContext, id: string, what: string): EditSource {
  const i = Number($<HTMLSelectElement>(id).value);
  const s = ctx.sources[i];
  if (!s) fail(`${what}: there is no motion to keep pieces of yet (generate a variation, or open a model folder with clip.f32)`);
  return s;
}

/** "SRC@OUT, ..." in seconds -> keyframe pieces. */
export function parseKeys(text: string): Piece[] {
  const items = text.split(',').map((t) => t.trim()).filter((t) => t);
  if (!items.length) fail('Poses: give at least one "source s @ output s", e.g. 1@0, 2.5@3');
  return items.map((item) => {
    const m = /^([-+0-9.eE]+)\s*@\s*([-+0-9.eE]+)$/.exec(item);
    const a = m ? Number(m[1]) : NaN, o = m ? Number(m[2]) : NaN;
    if (!Number.isFinite(a) || !Number.isFinite(o)) fail(`Poses: "${item}" is not "source seconds @ output seconds"`);
    return { src_start: a, src_end: a, out_start: o };
  });
}

/** Output time ranges of kept pieces, seconds. */
function pieceRanges(m: Pick<Manifest, 'frame_time'>, pieces: Piece[]): [number, number][] {
  const ft = m.frame_time;
  return pieces.map((p) => {
    const a = frame_of(p.src_start, ft), b = frame_of(p.src_end, ft), o = frame_of(p.out_start, ft);
    return [o * ft, (o + b - a) * ft];
  });
}

/** A guide (x_guide, guide), or nothing when it guides no value. */
function guided(g: { x_guide: Float32Array; guide: Float32Array }): { x_guide?: Float32Array; guide?: Float32Array } {
  return g.guide.some((v) => v > 0.5) ? g : {};
}

/** Kept pieces of one source as a request; the output must hold at least min_frames. */
function keepRequest(m: Manifest, kind: EditKind, src: EditSource, pieces: Piece[], frames: number, summary: string): EditRequest {
  if (frames < m.model.min_frames) fail(`the edit is ${frames} frames long, this model needs at least ${m.model.min_frames}: make it longer`);
  let known: Known;
  try {
    // every channel fixed on the kept frames; an SDEdit start continues each piece as its source did
    known = { ...keep_mask(m, src.features, pieces, frames), ...guided(context_guide(m, src.features, pieces, frames)) };
  } catch (e) {
    return fail(`${src.label}: ${(e as Error).message}`);
  }
  return { kind, frames, known, start: null, ranges: pieceRanges(m, pieces), joints: [], path: null, speed: null, summary };
}

/** The Edit panel read against the model and the motions on the page. */
export function readEdit(m: Manifest, ctx: EditContext): EditRequest {
  const kind = $<HTMLSelectElement>('edit-kind').value as EditKind;
  const ft = m.frame_time;
  const secs = (f: number) => `${(f * ft).toFixed(2)} s`;
  if (kind === 'inbetween') {
    const src = sourceAt(ctx, 'edit-source', 'In-between');
    const a0 = num('ib-a0', 'First piece from', 0), a1 = num('ib-a1', 'First piece to', 0);
    const b0 = num('ib-b0', 'Second piece from', 0), b1 = num('ib-b1', 'Second piece to', 0);
    const gap = frame_of(num('ib-gap', 'Gap', 0), ft);
    if (gap < 1) fail(`Gap: ${secs(gap)} is shorter than one frame (${secs(1)}): nothing would be generated between the pieces`);
    const nA = frame_of(a1, ft) - frame_of(a0, ft) + 1, nB = frame_of(b1, ft) - frame_of(b0, ft) + 1;
    const pieces = [{ src_start: a0, src_end: a1, out_start: 0 }, { src_start: b0, src_end: b1, out_start: (nA + gap) * ft }];
    return keepRequest(m, kind, src, pieces, nA + gap + Math.max(nB, 1),
      `in-between of ${src.label}: ${a0}-${a1} s, ${secs(gap)} generated, ${b0}-${b1} s`);
  }
  if (kind === 'extend') {
    const src = sourceAt(ctx, 'edit-source', 'Extend');
    const before = frame_of(num('ext-before', 'Before', 0, 600), ft), after = frame_of(num('ext-after', 'After', 0, 600), ft);
    if (before + after < 1) fail('Extend: Before and After are both 0: ask for at least one frame before or after the source');
    const pieces = [{ src_start: 0, src_end: (src.frames - 1) * ft, out_start: before * ft }];
    return keepRequest(m, kind, src, pieces, before + src.frames + after,
      `${src.label} extended by ${secs(before)} before and ${secs(after)} after`);
  }
  if (kind === 'keyframes') {
    const src = sourceAt(ctx, 'edit-source', 'Keyframes');
    const pieces = parseKeys($<HTMLInputElement>('kf-keys').value);
    return keepRequest(m, kind, src, pieces, ctx.lengthFrames(), `${pieces.length} pose${pieces.length > 1 ? 's' : ''} of ${src.label} pinned`);
  }
  if (kind === 'parts') return partsRequest(m, ctx);
  if (kind === 'path') return pathRequest(m, ctx);
  return fail(`Edit: "${kind}" is not one of ${EDIT_KINDS.join(', ')}`);
}

function partsRequest(m: Manifest, ctx: EditContext): EditRequest {
  const names = ctx.picked.map((j) => m.skeleton.names[j]);
  if (!names.length) fail('Body parts: no joint picked: click a joint on the skeleton to pick it and its subtree');
  const src = sourceAt(ctx, 'edit-source', 'Body parts'), C = m.features.num_channels;
  const joints = ctx.picked;
  if ($<HTMLSelectElement>('parts-mode').value === 'combine') {
    const other = sourceAt(ctx, 'parts-other', 'Other motion');
    const L = Math.min(src.frames, other.frames);
    if (L < m.model.min_frames) fail(`Body parts: the motions are ${L} frames long, this model needs at least ${m.model.min_frames}`);
    const cut = (s: EditSource) => {
      const out = new Float32Array(C * L);
      for (let c = 0; c < C; c++) out.set(s.features.subarray(c * s.frames, c * s.frames + L), c * L);
      return out;
    };
    return {
      kind: 'parts', frames: L, known: own_guide(combine_parts(m, cut(src), cut(other), names)), start: null, ranges: [[0, (L - 1) * m.frame_time]],
      joints, path: null, speed: null, summary: `${names.join(', ')} of ${src.label} with the rest of ${other.label}, joined where they meet`,
    };
  }
  const L = src.frames;
  if (L < m.model.min_frames) fail(`Body parts: ${src.label} is ${L} frames long, this model needs at least ${m.model.min_frames}`);
  const whole = [{ src_start: 0, src_end: (L - 1) * m.frame_time, out_start: 0 }];
  // the rest starts from the source's own frames (an SDEdit start), so it begins in step with the part kept
  const known = { ...keep_mask(m, src.features, whole, L, joint_channels(m, names)), ...keep_guide(m, src.features, whole, L) };
  return { kind: 'parts', frames: L, known, start: null, ranges: [[0, (L - 1) * m.frame_time]], joints, path: null, speed: null, summary: `${names.join(', ')} of ${src.label} kept, the rest generated` };
}

function pathRequest(m: Manifest, ctx: EditContext): EditRequest {
  if (ctx.loop) fail('Path: a seamless loop cannot walk a path, which does not end where it starts: untick Seamless loop');
  const ft = m.frame_time, L = ctx.lengthFrames();
  const travel = ctx.clip ? clip_travel(m, ctx.clip) : { perFrame: 0, phi: 0 };
  const asked = $<HTMLInputElement>('path-speed').value.trim();
  const speed = asked === '' ? travel.perFrame / ft : num('path-speed', 'Speed', 0);
  if (!(speed > 0)) fail(asked === '' ? 'Speed: the training clip does not travel (or is not available): give a speed in units per second' : `Speed: ${asked} is not above 0`);
  const shape = $<HTMLSelectElement>('path-shape').value;
  let points: number[][], closed = false;
  if (shape === 'line') points = line_points(speed * ft * (L - 1));
  else if (shape === 'circle') {
    points = circle_points(num('path-radius', 'Radius', 0));
    closed = true;
  } else {
    points = ctx.drawn;
    if (points.length < 2) fail(`Path: the drawn path has ${points.length} point${points.length === 1 ? '' : 's'}, it needs at least two: press Draw and click points on the ground`);
  }
  let req;
  try {
    req = path_root(m, points, L, speed, travel.phi, closed);
  } catch (e) {
    return fail(`Path: ${(e as Error).message}`);
  }
  const walk: Known = { x_known: req.x_known, mask: req.mask };
  const note = ctx.clip ? path_note(walk_share(m, ctx.clip)) : ''; // a clip whose root does not walk glides: say so
  const summary = `the root walks a ${shape === 'drawn' ? 'drawn path' : shape} at ${speed.toPrecision(3)} units/s`;
  const keys = $<HTMLInputElement>('path-keys').value.trim();
  if (!keys) return { kind: 'path', frames: L, known: walk, start: req.start, ranges: [], joints: [], path: points, speed, summary: summary + note };
  // Poses on the way: whole frames of the source pinned, the path's root channels winning where both fix one.
  const src = sourceAt(ctx, 'edit-source', 'Poses on the way'), pieces = parseKeys(keys);
  const posed = keepRequest(m, 'path', src, pieces, L, '');
  return {
    kind: 'path', frames: L, known: merge(posed.known, walk), start: req.start, ranges: posed.ranges, joints: [], path: points, speed,
    summary: `${summary}, with ${pieces.length} pose${pieces.length > 1 ? 's' : ''} of ${src.label} pinned on the way${note}`,
  };
}

/** Show only the fields of the chosen edit. */
export function showEditFields(): void {
  const kind = $<HTMLSelectElement>('edit-kind').value;
  for (const fs of document.querySelectorAll<HTMLElement>('#edit-form fieldset.edit-kind')) fs.hidden = fs.dataset.kind !== kind;
  // A path takes poses of the source only when "Poses on the way" are given.
  $('edit-source').closest('label')!.hidden = kind === 'path' && !$<HTMLInputElement>('path-keys').value.trim();
  $('parts-other').closest('label')!.hidden = $<HTMLSelectElement>('parts-mode').value !== 'combine';
  $('path-radius').closest('label')!.hidden = $<HTMLSelectElement>('path-shape').value !== 'circle';
}

/** Fill a select with the sources, keeping the chosen one by label when it is still there. */
export function fillSources(select: HTMLSelectElement, sources: EditSource[]): void {
  const was = select.selectedOptions[0]?.textContent;
  select.replaceChildren(...sources.map((s, i) => new Option(s.label, String(i))));
  const keep = sources.findIndex((s) => s.label === was);
  if (keep >= 0) select.value = String(keep);
}

/**
 * Where the herd goes: the crowd's Direction setting. "Milling" leaves every agent's motion as the
 * model makes it; "common heading" and "toward a target" make every agent walk a straight line
 * (the root's path fixed by inpainting, core/inpaint.ts path_root, at the clip's own speed and
 * travel direction) and turn it on the ground so that it heads the same way, or from its spot
 * toward the target point. Ground coordinates (a, b) and headings are core/ground.ts's (the
 * crowd's placements), file units.
 */
import { clip_travel, line_points, path_root } from '../../core/index';
import type { Known, Manifest } from '../../core/index';
import type { Direction } from '../../export/crowd';
import { ModelFileError } from '../../runtime/models';
import { $, readNumber } from '../../view/ui';

export type { Direction };

/** The Direction fields: #direction (mill, heading, target), #direction-heading (degrees), #target-a, #target-b. */
export function readDirection(): Direction {
  const kind = $<HTMLSelectElement>('direction').value;
  const num = (id: string, label: string) => {
    const v = readNumber(id, label, -1e9, 1e9, false);
    if (typeof v === 'string') throw new ModelFileError('Check the crowd settings', [v]);
    return v;
  };
  if (kind === 'heading') return { kind, heading: (num('direction-heading', 'Heading') * Math.PI) / 180 };
  if (kind === 'target') return { kind, a: num('target-a', 'Target a'), b: num('target-b', 'Target b') };
  return { kind: 'mill' };
}

/** Show the fields of the chosen direction only. */
export function showDirectionFields(): void {
  const kind = $<HTMLSelectElement>('direction').value;
  $('direction-heading').closest('label')!.hidden = kind !== 'heading';
  for (const id of ['target-a', 'target-b']) $(id).closest('label')!.hidden = kind !== 'target';
}

/** The root of an L-frame motion walking straight ahead at the clip's own speed: a request per
 *  length (cached), or an error when the clip does not travel. */
export function straightWalk(m: Manifest, clip: Float32Array | null): (L: number) => Known & { start: { position: number[]; yaw: number } } {
  const travel = clip ? clip_travel(m, clip) : null;
  if (!travel || !(travel.perFrame > 0)) {
    throw new ModelFileError('Check the crowd settings', ['Direction: the training clip does not travel (or this model folder has no clip.f32), so there is no walking speed to follow a heading with']);
  }
  const speed = travel.perFrame / m.frame_time, cache = new Map<number, ReturnType<typeof path_root>>();
  return (L) => {
    let r = cache.get(L);
    if (!r) cache.set(L, (r = path_root(m, line_points(speed * m.frame_time * (L - 1)), L, speed, travel.phi)));
    return r;
  };
}

/** The direction an agent's own motion travels, its root track (F, 2) ground (a, b): radians. */
export function travelAngle(track: ArrayLike<number>): number {
  const F = track.length / 2;
  return Math.atan2(track[2 * F - 1] - track[1], track[2 * F - 2] - track[0]);
}

/** The heading that turns an agent travelling at angle `own` to go the chosen way from (a, b); null when milling. */
export function aim(d: Direction, own: number): ((a: number, b: number) => number) | null {
  if (d.kind === 'heading') return () => d.heading - own;
  if (d.kind === 'target') return (a, b) => Math.atan2(d.b - b, d.a - a) - own;
  return null;
}

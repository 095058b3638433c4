/**
 * What an edit fixed, on the timeline: highlighted ranges under the #scrub slider (in the
 * #fixed-ranges strip of the transport), as fractions of the timeline's length.
 */
import { $ } from './ui';

/** Highlight these ranges of the timeline, [from, to] in seconds of a timeline `duration` seconds long; empty: none. */
export function showFixedRanges(ranges: [number, number][], duration: number): void {
  const strip = $('fixed-ranges');
  strip.replaceChildren();
  if (!(duration > 0)) return;
  for (const [from, to] of ranges) {
    const mark = document.createElement('span');
    mark.className = 'fixed-range';
    mark.style.left = `${(100 * Math.max(0, from)) / duration}%`;
    mark.style.width = `${(100 * Math.max(0, Math.min(duration, to) - from)) / duration}%`;
    mark.title = `fixed: ${from.toFixed(2)} to ${to.toFixed(2)} s`;
    strip.appendChild(mark);
  }
}

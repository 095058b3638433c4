/**
 * The crowd page's pure view rules: the timeline's length (the longest agent's), which agents
 * Hide / Solo / Show all leave on the stage, and the sphere "Frame all" fits in view.
 */
import { describe, expect, it } from 'vitest';
import { Visibility, crowdDuration } from '../../web/src/pages/crowd/timeline';
import { boundingSphere } from '../../web/src/view/crowdRenderer';
import { busyFrameMs } from '../../web/src/view/playback';

describe('crowd timeline', () => {
  it('is as long as the longest agent, first frame to last, and 0 with no agents', () => {
    expect(crowdDuration([61, 121, 91], 1 / 30)).toBeCloseTo(4, 12);
    expect(crowdDuration([], 1 / 30)).toBe(0);
    expect(crowdDuration([1], 1 / 30)).toBe(0);
  });
});

describe('crowd visibility', () => {
  it('hides one agent, solos one, and shows all again, reporting what changed', () => {
    const v = new Visibility();
    expect(v.set(2, true)).toBe(true);
    expect(v.set(2, true)).toBe(false);
    expect(v.isHidden(2)).toBe(true);
    expect(v.solo(3, 5)).toEqual([0, 1, 4]); // 2 was hidden already, 3 stays shown
    expect(v.list()).toEqual([0, 1, 2, 4]);
    expect(v.solo(2, 5)).toEqual([2, 3]); // soloing a hidden agent shows it and hides the last one
    expect(v.size).toBe(4);
    expect(v.showAll()).toEqual([0, 1, 3, 4]);
    expect(v.size).toBe(0);
    expect(v.set(0, false)).toBe(false);
  });
});

describe('crowd frame-all sphere', () => {
  it('encloses the shown agents\' points and leaves out hidden agents and agents not drawn yet', () => {
    const P = 2;
    // Agent 0: (0,0,0) and (2,0,0); agent 1 (hidden): far away; agent 2: (0,4,0) and (2,4,0); agent 3: not drawn (-1e9).
    const pts = Float32Array.from([0, 0, 0, 2, 0, 0, 100, 100, 100, 101, 100, 100, 0, 4, 0, 2, 4, 0, -1e9, -1e9, -1e9, -1e9, -1e9, -1e9]);
    const s = boundingSphere(pts, P, [true, false, true, true])!;
    expect(s.centre).toEqual([1, 2, 0]);
    expect(s.radius).toBeCloseTo(Math.sqrt(5), 6);
    expect(boundingSphere(pts, P, [false, false, false, true])).toBeNull();
  });
});

describe('drawing while the workers generate', () => {
  it('draws at most twice a second, at least every 4 s, and otherwise takes a tenth of the time', () => {
    expect(busyFrameMs(0)).toBe(500);
    expect(busyFrameMs(16.7)).toBe(500); // a cheap frame: the old 2 fps
    expect(busyFrameMs(80)).toBe(800); // 50 bodies on a software renderer
    expect(busyFrameMs(242)).toBe(2420); // 200 bodies
    expect(busyFrameMs(1e6)).toBe(4000);
  });
});

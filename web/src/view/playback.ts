/**
 * Playback, shared by every page: play/pause, the timeline scrubber, speed, loop, frame numbers
 * and frame stepping, an fps readout, and the animation loop that asks a stage to draw.
 *
 * Time is seconds of motion; `frameTime` maps it to frames, so a 120 fps clip plays at real
 * speed and frame n is shown at n * frameTime. While paused the loop draws only when something
 * changed (scrub, step, orbit, new motions).
 *
 * The transport's elements, by id (each optional but #play): #play, #scrub, #time-text (frame
 * and seconds), #speed, #play-loop, #fps-text. Keys (not while typing in a field): Space plays or
 * pauses, Left/Right step one frame (Shift: ten), Home/End go to the first/last frame. Scrubbing
 * or stepping pauses.
 */
import type { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { typingIn } from './ui';

/** What Playback draws: a stage that poses everything at a time and renders. */
export interface Drawable {
  render(time: number): void;
  readonly controls: OrbitControls;
  readonly canvas: HTMLElement;
  /** True on a software rasterizer: Playback then draws at most 30 frames a second. */
  readonly software: boolean;
}

export interface PlaybackOptions {
  /** Shortest time between two draws right now, ms (default: 1000/30 on software GL, else 0). */
  minFrameMs?: () => number;
}

const el = <T extends HTMLElement>(id: string): T | null => document.getElementById(id) as T | null;

/** Playback as a page reports it to tests and benchmarks. */
export interface PlaybackSnapshot {
  time: number;
  frame: number;
  frames: number;
  duration: number;
  playing: boolean;
  loop: boolean;
  speed: number;
  fps: number;
}

/** The least time between draws while a page's workers generate: drawing then takes about a
 *  tenth of the time at most (`cost`: Playback.drawCost, ms), at least every 4 s and at most
 *  twice a second, so the motions arriving show while the cores stay with the sampling. */
export function busyFrameMs(cost: number): number {
  return Math.min(4000, Math.max(500, 10 * cost));
}

export class Playback {
  time = 0;
  duration = 0;
  playing = true;
  speed = 1;
  loop = true;
  /** Seconds per frame of the motions shown. */
  frameTime = 1 / 30;
  /** Frames drawn per second, measured over the last second. */
  fps = 0;
  /** What the last draw cost, ms: from the tick that drew to the next tick, so a renderer that
   *  rasterizes after render() returns (a software one in the GPU process) is counted too. */
  drawCost = 0;
  private drewAt = -1;
  private dirty = true;
  private last = performance.now();
  private lastDraw = -Infinity;
  private fpsCount = 0;
  private fpsSince = performance.now();
  private minFrameMs: () => number;

  constructor(private stage: Drawable, opts: PlaybackOptions = {}) {
    const fixed = stage.software ? 1000 / 30 : 0;
    this.minFrameMs = opts.minFrameMs ?? (() => fixed);
    el<HTMLButtonElement>('play')!.onclick = () => this.setPlaying(!this.playing);
    const scrub = el<HTMLInputElement>('scrub');
    if (scrub) {
      scrub.oninput = () => {
        if (this.playing) this.setPlaying(false);
        this.time = Number(scrub.value) * this.duration;
        this.dirty = true;
      };
    }
    const speed = el<HTMLSelectElement>('speed');
    if (speed) speed.onchange = () => { this.speed = Number(speed.value); };
    const loop = el<HTMLInputElement>('play-loop');
    if (loop) loop.onchange = () => { this.loop = loop.checked; };
    stage.controls.addEventListener('change', () => { this.dirty = true; });
    new ResizeObserver(() => { this.dirty = true; }).observe(stage.canvas);
    window.addEventListener('keydown', (ev) => this.key(ev));
    requestAnimationFrame((t) => this.tick(t));
  }

  snapshot(): PlaybackSnapshot {
    const { time, frame, frames, duration, playing, loop, speed, fps } = this;
    return { time, frame, frames, duration, playing, loop, speed, fps };
  }

  /** Frames of the longest motion shown (0 when none). */
  get frames(): number {
    return this.duration > 0 ? Math.round(this.duration / this.frameTime) + 1 : 0;
  }

  /** The frame shown now, 0-based (the nearest one). */
  get frame(): number {
    return Math.round(this.time / this.frameTime);
  }

  setPlaying(on: boolean): void {
    this.playing = on;
    if (on && !this.loop && this.time >= this.duration) this.time = 0;
    el('play')!.textContent = on ? 'Pause' : 'Play';
    this.dirty = true;
  }

  setDuration(seconds: number): void {
    this.duration = seconds;
    this.time = Math.min(this.time, seconds);
    this.dirty = true;
  }

  restart(): void {
    this.time = 0;
    this.setPlaying(true);
  }

  /** Pause and go to frame f (clamped to the timeline). */
  seekFrame(f: number): void {
    if (this.playing) this.setPlaying(false);
    this.time = Math.max(0, Math.min(this.duration, Math.round(f) * this.frameTime));
    this.dirty = true;
  }

  /** Ask for a draw on the next animation frame (something on the stage changed). */
  invalidate(): void {
    this.dirty = true;
  }

  private key(ev: KeyboardEvent): void {
    if (typingIn(ev.target) || ev.ctrlKey || ev.metaKey || ev.altKey) return;
    // A control the keyboard focused keeps its own keys: Space presses a button, arrows move a slider.
    const tag = (ev.target as HTMLElement | null)?.tagName, type = (ev.target as HTMLInputElement | null)?.type;
    if (ev.code === 'Space' && (tag === 'BUTTON' || type === 'checkbox' || type === 'radio')) return;
    if (ev.code !== 'Space' && type === 'range') return;
    const by = ev.shiftKey ? 10 : 1;
    if (ev.code === 'Space') this.setPlaying(!this.playing);
    else if (ev.code === 'ArrowRight') this.seekFrame(this.frame + by);
    else if (ev.code === 'ArrowLeft') this.seekFrame(this.frame - by);
    else if (ev.code === 'Home') this.seekFrame(0);
    else if (ev.code === 'End') this.seekFrame(this.frames - 1);
    else return;
    ev.preventDefault();
  }

  private tick(now: number): void {
    const dt = Math.min(0.1, (now - this.last) / 1000);
    this.last = now;
    if (this.drewAt >= 0) {
      this.drawCost = now - this.drewAt;
      this.drewAt = -1;
    }
    if (this.playing && this.duration > 0) {
      this.time += dt * this.speed;
      if (this.time > this.duration) {
        if (this.loop) this.time %= this.duration;
        else {
          this.time = this.duration;
          this.setPlaying(false);
        }
      }
      this.dirty = true;
    }
    if (this.dirty && now - this.lastDraw >= this.minFrameMs() - 1) {
      this.dirty = false;
      this.lastDraw = now;
      this.stage.render(this.time);
      this.drewAt = now;
      this.fpsCount++;
      this.showTime();
    }
    if (now - this.fpsSince >= 1000) {
      this.fps = (this.fpsCount * 1000) / (now - this.fpsSince);
      this.fpsCount = 0;
      this.fpsSince = now;
      const fps = el('fps-text');
      if (fps) fps.textContent = `${this.fps.toFixed(0)} fps`;
    }
    requestAnimationFrame((t) => this.tick(t));
  }

  private showTime(): void {
    const scrub = el<HTMLInputElement>('scrub');
    if (scrub) scrub.value = String(this.duration ? this.time / this.duration : 0);
    const text = el('time-text');
    if (text) {
      const last = Math.max(0, this.frames - 1);
      text.textContent = `frame ${this.frame} / ${last} · ${this.time.toFixed(2)} / ${this.duration.toFixed(2)} s`;
    }
  }
}

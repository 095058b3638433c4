/**
 * Playback: play/pause, the timeline scrubber, speed, loop and follow, and the animation loop
 * that asks the viewer to draw. Time is seconds of motion; the clip's frame time maps it to
 * frames, so a 120 fps clip plays at real speed. While paused the loop draws only when
 * something changed (scrub, orbit, new motions).
 */
import { $ } from './ui';
import type { Viewer } from './viewer';

export class Playback {
  time = 0;
  duration = 0;
  playing = true;
  speed = 1;
  loop = true;
  private dirty = true;
  private last = performance.now();
  private lastDraw = -Infinity;
  /** Shortest time between two draws, ms: 30 fps on a software rasterizer, else every frame. */
  private minFrameMs: number;

  constructor(private viewer: Viewer) {
    this.minFrameMs = viewer.software ? 1000 / 30 : 0;
    const play = $<HTMLButtonElement>('play'), scrub = $<HTMLInputElement>('scrub');
    play.onclick = () => this.setPlaying(!this.playing);
    scrub.oninput = () => {
      this.time = Number(scrub.value) * this.duration;
      this.dirty = true;
    };
    $<HTMLSelectElement>('speed').onchange = (ev) => { this.speed = Number((ev.target as HTMLSelectElement).value); };
    $<HTMLInputElement>('loop').onchange = (ev) => { this.loop = (ev.target as HTMLInputElement).checked; };
    $<HTMLInputElement>('follow').onchange = (ev) => {
      viewer.follow = (ev.target as HTMLInputElement).checked;
      this.dirty = true;
    };
    viewer.controls.addEventListener('change', () => { this.dirty = true; });
    new ResizeObserver(() => { this.dirty = true; }).observe(viewer.renderer.domElement);
    window.addEventListener('keydown', (ev) => {
      const tag = (ev.target as HTMLElement).tagName;
      if (ev.code === 'Space' && tag !== 'INPUT' && tag !== 'SELECT' && tag !== 'BUTTON') {
        ev.preventDefault();
        this.setPlaying(!this.playing);
      }
    });
    requestAnimationFrame((t) => this.tick(t));
  }

  setPlaying(on: boolean): void {
    this.playing = on;
    if (on && !this.loop && this.time >= this.duration) this.time = 0;
    $('play').textContent = on ? 'Pause' : 'Play';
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

  private tick(now: number): void {
    const dt = Math.min(0.1, (now - this.last) / 1000);
    this.last = now;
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
    if (this.dirty && now - this.lastDraw >= this.minFrameMs - 1) {
      this.dirty = false;
      this.lastDraw = now;
      this.viewer.render(this.time);
      $<HTMLInputElement>('scrub').value = String(this.duration ? this.time / this.duration : 0);
      $('time-text').textContent = `${this.time.toFixed(2)} / ${this.duration.toFixed(2)} s`;
    }
    requestAnimationFrame((t) => this.tick(t));
  }
}

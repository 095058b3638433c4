/**
 * The export options' controls, the same in both pages (index.html, crowd.html), made here inside
 * their #export-options: #export-fps (a select of "clip" and the core EXPORT_FPS rates),
 * #export-in-place and #export-fixed-heading (checkboxes; "no turning" applies only in place).
 * They are read at each download, so a change needs no redraw.
 */
import { EXPORT_FPS, type ExportOptions } from '../core/index';
import { $ } from './ui';

/** The options the controls say now. */
export function exportOptions(): ExportOptions {
  const fps = $<HTMLSelectElement>('export-fps').value;
  const inPlace = $<HTMLInputElement>('export-in-place').checked;
  const fixed = $<HTMLInputElement>('export-fixed-heading').checked;
  const rate = fps === 'clip' ? 'clip' : Number(fps);
  if (rate !== 'clip' && !(EXPORT_FPS as readonly number[]).includes(rate)) throw new Error(`#export-fps: ${fps} is not one of the export frame rates`);
  return { fps: rate, inPlace, heading: inPlace && fixed ? 'remove' : 'keep' };
}

/** The controls inside #export-options (once). */
function makeControls(box: HTMLElement): void {
  const label = (title: string, ...kids: (Node | string)[]) => {
    const l = document.createElement('label');
    l.title = title;
    l.append(...kids);
    return l;
  };
  const check = (id: string) => {
    const c = document.createElement('input');
    c.type = 'checkbox';
    c.id = id;
    return c;
  };
  const fps = document.createElement('select');
  fps.id = 'export-fps';
  for (const v of ['clip', ...EXPORT_FPS]) fps.add(new Option(v === 'clip' ? 'clip rate' : `${v} fps`, String(v), v === 'clip', v === 'clip'));
  box.append(
    label('Frame rate of the BVH and GLB downloads; another rate is resampled (rotations slerped)', 'Export at ', fps),
    label("Downloads without the root's travel on the ground: it stays where it starts", check('export-in-place'), ' In place'),
    label('In place, the body also keeps its first heading (no turning)', check('export-fixed-heading'), ' no turning'));
}

/** Make the controls (once), name the clip rate (frameTime seconds per frame), and let "no turning" follow "In place". */
export function bindExportControls(frameTime: number | null): void {
  const box = $('export-options');
  if (!box.children.length) makeControls(box);
  const clip = $<HTMLSelectElement>('export-fps').querySelector<HTMLOptionElement>('option[value="clip"]');
  if (clip) clip.textContent = frameTime ? `clip rate (${Number((1 / frameTime).toFixed(2))} fps)` : 'clip rate';
  const inPlace = $<HTMLInputElement>('export-in-place'), fixed = $<HTMLInputElement>('export-fixed-heading');
  fixed.disabled = !inPlace.checked;
  inPlace.onchange = () => { fixed.disabled = !inPlace.checked; };
}

/**
 * Small DOM helpers: typed element lookup, the in-page error panel, and number fields read with
 * their limits (a bad value becomes a sentence naming the field and what was expected).
 */
import { isCharacterFile } from './character';

export function $<T extends HTMLElement = HTMLElement>(id: string): T {
  const el = document.getElementById(id);
  if (!el) throw new Error(`index.html has no element #${id}`);
  return el as T;
}

const panel = () => $('errors');

/** Show a failure in the page (over the top of the stage, with a close button): a headline and
 *  one line per problem. */
export function showError(headline: string, problems: string[] = []): void {
  const el = panel();
  el.replaceChildren();
  const h = document.createElement('strong');
  h.textContent = headline;
  el.appendChild(h);
  if (problems.length) {
    const ul = document.createElement('ul');
    for (const p of problems) {
      const li = document.createElement('li');
      li.textContent = p;
      ul.appendChild(li);
    }
    el.appendChild(ul);
  }
  const close = document.createElement('button');
  close.type = 'button';
  close.className = 'close';
  close.title = 'Dismiss';
  close.setAttribute('aria-label', 'Dismiss');
  close.textContent = '×';
  close.onclick = () => clearError();
  el.appendChild(close);
  el.hidden = false;
  console.error(headline, problems);
}

/** Whether a key press on `target` is typing (a text or number field, a select, a text area),
 *  which page shortcuts must leave alone. */
export function typingIn(target: EventTarget | null): boolean {
  const el = target as HTMLElement | null;
  if (!el || !el.tagName) return false;
  if (el.tagName === 'TEXTAREA' || el.tagName === 'SELECT' || el.isContentEditable) return true;
  if (el.tagName !== 'INPUT') return false;
  const type = (el as HTMLInputElement).type;
  return !['checkbox', 'radio', 'button', 'submit', 'range'].includes(type);
}

/**
 * Buttons and check boxes clicked with the mouse give the focus back to the page, so the next
 * Space plays or pauses instead of pressing the same button again (a second download). Keyboard
 * users keep the focus where they tabbed to (a click from a key press has event.detail 0).
 */
export function releaseFocusAfterClicks(): void {
  document.addEventListener('click', (ev) => {
    const el = ev.target as HTMLElement | null;
    if (ev.detail === 0 || !el) return;
    const control = el.closest('button, input[type=checkbox], input[type=range], label');
    if (control) (document.activeElement as HTMLElement | null)?.blur();
  });
}

/** Files dropped anywhere on the page or picked with the #file-input picker go to `open`; the
 *  #dropzone lights up while files are dragged over the page. With `openCharacter`, files that
 *  hold a character (.glb, .gltf, .fbx) and no model (.onnx, .json) go there instead, so a
 *  character dropped alone leaves the model loaded. */
export function bindFileDrop(open: (files: File[]) => void, openCharacter?: (files: File[]) => void): void {
  const route = (files: File[]) => {
    const model = files.some((f) => /\.(onnx|json)$/i.test(f.name));
    if (openCharacter && !model && files.some((f) => isCharacterFile(f.name))) openCharacter(files);
    else open(files);
  };
  $<HTMLInputElement>('file-input').addEventListener('change', (ev) => {
    const input = ev.target as HTMLInputElement;
    route([...(input.files ?? [])]);
    input.value = '';
  });
  const zone = $('dropzone');
  window.addEventListener('dragover', (ev) => { ev.preventDefault(); zone.classList.add('over'); });
  window.addEventListener('dragleave', () => zone.classList.remove('over'));
  window.addEventListener('drop', (ev) => {
    ev.preventDefault();
    zone.classList.remove('over');
    route([...(ev.dataTransfer?.files ?? [])]);
  });
}

/** Show every uncaught error and unhandled rejection of the page in its error panel. */
export function showUnexpectedErrors(): void {
  window.addEventListener('error', (ev) => showError('Unexpected error', [ev.message]));
  window.addEventListener('unhandledrejection', (ev) => {
    const r = ev.reason;
    showError('Unexpected error', [r instanceof Error ? r.message : String(r)]);
  });
}

export function clearError(): void {
  const el = panel();
  el.hidden = true;
  el.replaceChildren();
}

/** The integer or number in field #id, or a sentence saying why it is not usable. */
export function readNumber(id: string, label: string, min: number, max: number, integer: boolean): number | string {
  const raw = $<HTMLInputElement>(id).value.trim();
  const v = Number(raw);
  if (raw === '' || !Number.isFinite(v)) return `${label}: "${raw}" is not a number`;
  if (integer && !Number.isInteger(v)) return `${label}: ${raw} is not a whole number`;
  if (v < min || v > max) return `${label}: ${raw} is outside ${min} to ${max}`;
  return v;
}

/** "1.2 s", "3 min 5 s". */
export function formatSeconds(s: number): string {
  if (!Number.isFinite(s)) return '…';
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
}

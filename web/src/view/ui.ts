/**
 * Small DOM helpers: typed element lookup, the in-page error panel, and number fields read with
 * their limits (a bad value becomes a sentence naming the field and what was expected).
 */

export function $<T extends HTMLElement = HTMLElement>(id: string): T {
  const el = document.getElementById(id);
  if (!el) throw new Error(`index.html has no element #${id}`);
  return el as T;
}

const panel = () => $('errors');

/** Show a failure in the page: a headline and one line per problem. */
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
  el.hidden = false;
  console.error(headline, problems);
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

/**
 * Entry point of the crowd page (web/crowd.html): start the crowd controller, expose its state
 * for tests and benchmarks (window.__crowd), and show every unexpected error in the page.
 */
import { showError } from '../app/ui';
import { CrowdPage } from './page';

declare global {
  interface Window {
    __crowd?: CrowdPage['state'];
  }
}

window.addEventListener('error', (ev) => showError('Unexpected error', [ev.message]));
window.addEventListener('unhandledrejection', (ev) => {
  const r = ev.reason;
  showError('Unexpected error', [r instanceof Error ? r.message : String(r)]);
});

const page = new CrowdPage();
window.__crowd = page.state;
void page.start();

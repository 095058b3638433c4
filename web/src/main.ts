/**
 * Entry point of the page: start the app, expose its state for tests and benchmarks
 * (window.__herd), and make sure no error is ever only in the console.
 */
import { App } from './app/app';
import { showError } from './app/ui';

declare global {
  interface Window {
    __herd?: App['state'];
  }
}

window.addEventListener('error', (ev) => showError('Unexpected error', [ev.message]));
window.addEventListener('unhandledrejection', (ev) => {
  const r = ev.reason;
  showError('Unexpected error', [r instanceof Error ? r.message : String(r)]);
});

const app = new App();
window.__herd = app.state;
void app.start();

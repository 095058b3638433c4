/**
 * Entry point of the page: start the app, expose its state for tests and benchmarks
 * (window.__herd), and make sure no error is ever only in the console.
 */
import { App } from './app';
import { releaseFocusAfterClicks, showUnexpectedErrors } from '../../view/ui';

declare global {
  interface Window {
    __herd?: App['state'];
  }
}

showUnexpectedErrors();
releaseFocusAfterClicks();

const app = new App();
window.__herd = app.state;
void app.start();

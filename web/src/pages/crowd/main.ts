/**
 * Entry point of the crowd page (web/crowd.html): start the crowd controller, expose its state
 * for tests and benchmarks (window.__crowd), and show every unexpected error in the page.
 */
import { showUnexpectedErrors } from '../../view/ui';
import { CrowdPage } from './page';

declare global {
  interface Window {
    __crowd?: CrowdPage['state'];
  }
}

showUnexpectedErrors();

const page = new CrowdPage();
window.__crowd = page.state;
void page.start();

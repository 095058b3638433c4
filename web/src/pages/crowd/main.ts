/**
 * Entry point of the crowd page (web/crowd.html): start the crowd controller, expose its state
 * for tests and benchmarks (window.__crowd), show every unexpected error in the page, and give
 * the focus back after mouse clicks so that Space always plays or pauses.
 */
import { releaseFocusAfterClicks, showUnexpectedErrors } from '../../view/ui';
import { CrowdPage } from './page';

declare global {
  interface Window {
    __crowd?: CrowdPage['state'];
  }
}

showUnexpectedErrors();
releaseFocusAfterClicks();

const page = new CrowdPage();
window.__crowd = page.state;
void page.start();

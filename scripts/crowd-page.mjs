/**
 * The crowd page driven from a benchmark script (bench-steps.mjs, bench-lock-crowd.mjs): open it in
 * headless Chromium, generate a crowd, read back window.__crowd.lastRun.
 */

/** A crowd page of `server` (tests/browser/server.mjs) opened with `query`, once it is ready; log: a line sink for page errors. */
export async function openCrowd(browser, server, query, log) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  page.on('pageerror', (e) => log(`[page error] ${e.message}`));
  await page.goto(`${server.url}crowd.html${query}`);
  await page.waitForFunction(() => ['ready', 'error'].includes(window.__crowd?.status), null, { timeout: 120_000 });
  if ((await page.evaluate(() => window.__crowd.status)) !== 'ready') throw new Error(`the crowd page did not open: ${await page.innerText('#errors')}`);
  return page;
}

/**
 * Generate `count` seamless loops of `seconds` each on `page` (seed 1), "Lock feet" set to `lockFeet`
 * first when given; returns window.__crowd.lastRun (wallMs: click to last agent shown).
 */
export async function generate(page, count, seconds, lockFeet) {
  await page.fill('#count', String(count));
  await page.fill('#min-length', String(seconds));
  await page.fill('#max-length', String(seconds));
  await page.fill('#seed', '1');
  await page.setChecked('#loop', true);
  if (lockFeet !== undefined) await page.setChecked('#lock-feet', lockFeet);
  await page.evaluate(() => { window.__before = window.__crowd.lastRun; });
  await page.click('#generate');
  await page.waitForFunction(() => (window.__crowd.status === 'ready' && window.__crowd.lastRun !== window.__before)
    || !document.getElementById('errors').hidden, null, { timeout: 900_000, polling: 200 });
  const err = await page.evaluate(() => (document.getElementById('errors').hidden ? '' : document.getElementById('errors').innerText));
  if (err) throw new Error(`generation failed: ${err}`);
  return page.evaluate(() => window.__crowd.lastRun);
}

// The dashboard's session against a real magalignd (no jobs run): the bearer token on every
// API call, the login page on a 401, log out; the banner while the server is away.
import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import { Daemon, openBrowser, screenshot } from './harness.mjs';

const d = new Daemon();
let browser;
let page;

before(async () => {
  await d.start();
  ({ browser, page } = await openBrowser());
});
after(async () => {
  await browser?.close();
  await d.cleanup();
});

test('a pasted token goes with every API call; a 401 shows the login page; log out forgets it', async () => {
  const auth = [];
  page.on('request', (r) => r.url().includes('/api/v1/') && auth.push(r.headers().authorization));
  await page.goto(`${d.url}/#/login`);
  await page.getByLabel('API token').fill('tok-123');
  await page.getByRole('button', { name: 'Sign in' }).click();
  await page.waitForURL(/#\/jobs$/);
  await page.getByText('No jobs yet').waitFor();
  await page.getByRole('link', { name: 'Submit', exact: true }).click();
  await page.getByLabel('Preset').waitFor();
  assert.ok(auth.length >= 3);
  assert.deepEqual(new Set(auth), new Set(['Bearer tok-123']));
  assert.equal(await page.evaluate(() => sessionStorage.getItem('magalign.token')), 'tok-123');

  // The daemon answers without auth for now: a refusal is played by the browser here.
  await page.route('**/api/v1/**', (route) => route.fulfill({
    status: 401, contentType: 'application/json', body: JSON.stringify({ error: 'a valid bearer token is required', details: [] }),
  }));
  await page.getByRole('link', { name: 'Jobs' }).click();
  await page.getByText('The server refused that token').waitFor();
  await page.getByRole('heading', { name: 'Sign in' }).waitFor();
  assert.equal(await page.evaluate(() => sessionStorage.getItem('magalign.token')), null);
  await screenshot(page, 'login');

  await page.unroute('**/api/v1/**');
  await page.getByLabel('API token').fill('tok-456');
  await page.getByRole('button', { name: 'Sign in' }).click();
  await page.getByRole('heading', { name: 'Jobs' }).waitFor();
  assert.equal(auth.at(-1), 'Bearer tok-456');
  await page.getByRole('button', { name: 'Log out' }).click();
  await page.getByRole('heading', { name: 'Sign in' }).waitFor();
  assert.equal(await page.evaluate(() => sessionStorage.getItem('magalign.token')), null);
  assert.ok(await page.getByRole('button', { name: 'Log out' }).isHidden());
  await page.getByRole('link', { name: 'Jobs' }).click();
  await page.getByText('No jobs yet').waitFor();
  assert.equal(auth.at(-1), undefined, 'no token after logging out');
  assert.deepEqual(page.errors, []);
});

test('a banner says when the server cannot be reached, and goes when it is back', async () => {
  await page.goto(`${d.url}/#/jobs`);
  await page.getByText('No jobs yet').waitFor();
  await d.stop();
  await page.getByRole('link', { name: 'Submit', exact: true }).click();
  const banner = page.getByRole('alert').filter({ hasText: 'The server cannot be reached' });
  await banner.waitFor();
  await screenshot(page, 'error-banner');
  await d.start();  // same port, same database
  await banner.waitFor({ state: 'hidden', timeout: 10000 });
  await page.getByLabel('Preset').waitFor();
});

// The dashboard's session against a real magalignd (no jobs run): the bearer token on every
// API call, the login page on a 401, log out; the banner while the server is away.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { dashboard, screenshot } from './harness.mjs';

const t = dashboard();

test('a pasted token goes with every API call; a 401 shows the login page; log out forgets it', async () => {
  const auth = [];
  t.page.on('request', (r) => r.url().includes('/api/v1/') && auth.push(r.headers().authorization));
  await t.page.goto(`${t.d.url}/#/login`);
  await t.page.getByLabel('API token').fill('tok-123');
  await t.page.getByRole('button', { name: 'Sign in' }).click();
  await t.page.waitForURL(/#\/jobs$/);
  await t.page.getByText('No jobs yet').waitFor();
  await t.page.getByRole('link', { name: 'Submit', exact: true }).click();
  await t.page.getByLabel('Preset').waitFor();
  assert.ok(auth.length >= 3);
  assert.deepEqual(new Set(auth), new Set(['Bearer tok-123']));
  assert.equal(await t.page.evaluate(() => sessionStorage.getItem('magalign.token')), 'tok-123');

  // The daemon answers without auth for now: a refusal is played by the browser here.
  await t.page.route('**/api/v1/**', (route) => route.fulfill({
    status: 401, contentType: 'application/json', body: JSON.stringify({ error: 'a valid bearer token is required', details: [] }),
  }));
  await t.page.getByRole('link', { name: 'Jobs' }).click();
  await t.page.getByText('The server refused that token').waitFor();
  await t.page.getByRole('heading', { name: 'Sign in' }).waitFor();
  assert.equal(await t.page.evaluate(() => sessionStorage.getItem('magalign.token')), null);
  await screenshot(t.page, 'login');

  await t.page.unroute('**/api/v1/**');
  await t.page.getByLabel('API token').fill('tok-456');
  await t.page.getByRole('button', { name: 'Sign in' }).click();
  await t.page.getByRole('heading', { name: 'Jobs' }).waitFor();
  assert.equal(auth.at(-1), 'Bearer tok-456');
  await t.page.getByRole('button', { name: 'Log out' }).click();
  await t.page.getByRole('heading', { name: 'Sign in' }).waitFor();
  assert.equal(await t.page.evaluate(() => sessionStorage.getItem('magalign.token')), null);
  assert.ok(await t.page.getByRole('button', { name: 'Log out' }).isHidden());
  await t.page.getByRole('link', { name: 'Jobs' }).click();
  await t.page.getByText('No jobs yet').waitFor();
  assert.equal(auth.at(-1), undefined, 'no token after logging out');
  assert.deepEqual(t.page.errors, []);
});

test('a banner says when the server cannot be reached, and goes when it is back', async () => {
  await t.page.goto(`${t.d.url}/#/jobs`);
  await t.page.reload();
  await t.page.getByText('No jobs yet').waitFor();
  // From the keyboard: the skip link leads into the view, which stays.
  await t.page.keyboard.press('Tab');
  await t.page.keyboard.press('Enter');
  assert.equal(await t.page.evaluate(() => [document.activeElement.id, location.hash].join(' ')), 'main #/jobs');
  await t.d.stop();
  await t.page.getByRole('link', { name: 'Submit', exact: true }).click();
  const banner = t.page.getByRole('alert').filter({ hasText: 'The server cannot be reached' });
  await banner.waitFor();
  await screenshot(t.page, 'error-banner');
  await t.d.start();  // same port, same database
  await banner.waitFor({ state: 'hidden', timeout: 10000 });
  await t.page.getByLabel('Preset').waitFor();
});

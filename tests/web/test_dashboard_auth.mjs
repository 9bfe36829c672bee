// The dashboard against a magalignd with auth on (real tokens from `magalignd user add`):
// the login page at the first 401, a wrong token refused, each user seeing their own jobs
// only, another user's job answered 404 like one that does not exist, the job page live
// through the event stream and the snapshot pictures fetched with the token, all under the daemon's Content-Security-Policy.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { SMALL, dashboard, screenshot } from './harness.mjs';

const t = dashboard(['--auth', 'on']);

test('signing in with a real token; own jobs only; 404 for another user\'s job', async () => {
  const alice = t.d.addUser('alice');
  const bob = t.d.addUser('bob');
  const mine = await t.d.submit({ ...SMALL, set: { ...SMALL.set, name: 'alice-job' } }, alice);
  const theirs = await t.d.submit({ ...SMALL, set: { ...SMALL.set, name: 'bob-job' } }, bob);

  await t.page.goto(`${t.d.url}/#/jobs`);
  await t.page.getByRole('heading', { name: 'Sign in' }).waitFor();
  await t.page.getByLabel('API token').fill(bob.slice(0, -1) + (bob.endsWith('0') ? '1' : '0'));
  await t.page.getByRole('button', { name: 'Sign in' }).click();
  await t.page.getByText('The server refused that token').waitFor();

  await t.page.getByLabel('API token').fill(alice);
  await t.page.getByRole('button', { name: 'Sign in' }).click();
  await t.page.getByRole('link', { name: `#${mine.id} alice-job` }).waitFor();
  assert.equal(await t.page.getByText('bob-job').count(), 0, 'bob\'s job is not in alice\'s list');

  await t.page.getByRole('link', { name: `#${mine.id} alice-job` }).click();
  await t.page.getByText('succeeded').first().waitFor({ timeout: 60000 });
  // A snapshot picture comes through the token as a blob: URL, which the policy allows.
  await t.page.waitForFunction(() => [...document.images].some((i) => i.src.startsWith('blob:') && i.naturalWidth > 0),
    null, { timeout: 30000 });
  await screenshot(t.page, 'auth-own-job');

  await t.page.goto(`${t.d.url}/#/jobs/${theirs.id}`);
  await t.page.getByText(`no job ${theirs.id}`).waitFor();
  assert.deepEqual(t.page.errors, [], 'no script errors, no Content-Security-Policy refusals');
});

// The dashboard's views against a real magalignd running small jobs: submit through the
// form and watch the job succeed, the jobs table live, cancel, validation errors at their
// fields, compare. Screenshots of each view go to ARTIFACTS.
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { test } from 'node:test';
import { countColour, dashboard, screenshot, SMALL, waitFor } from './harness.mjs';

const BLUE = [31, 119, 180];  // the first colour of web/js/plots.js
const RED = [214, 39, 40];    // the second
const t = dashboard();

test('a job submitted through the form lands on its page and is followed until it succeeds', async () => {
  await t.page.goto(`${t.d.url}/#/jobs`);
  await t.page.getByText('No jobs yet').waitFor();
  await t.page.getByRole('link', { name: 'Submit a job' }).click();
  await t.page.getByLabel('Preset').selectOption('quick');
  await t.page.getByLabel('Name').fill('from-the-form');
  await t.page.getByLabel('Particles N').fill('100');
  await t.page.getByLabel('Stage 2 duration').fill('0.5');
  await t.page.getByLabel('Seed').fill('7');
  await screenshot(t.page, 'submit');
  await t.page.getByRole('button', { name: 'Submit' }).click();
  await t.page.waitForURL(/#\/jobs\/1$/);
  await t.page.locator('h1 .badge', { hasText: 'succeeded' }).waitFor({ timeout: 60000 });

  const job = (await t.d.api('/api/v1/jobs/1')).body;
  assert.equal(job.name, 'from-the-form');
  assert.equal(job.spec.particles.count, 100);
  assert.equal(job.spec.alignment.duration_us, 0.5);
  assert.equal(job.spec.seed, 7);

  // The α curve is on its canvas, the summary and the histogram are shown.
  await waitFor(async () => (await countColour(t.page, 'figure[aria-label="Alignment α(t)"] canvas', BLUE)) > 100, 5000, 'the α curve');
  await t.page.locator('table.kv th', { hasText: 'alpha_final' }).waitFor();
  await t.page.locator('figure[aria-label^="cos φ"] canvas').waitFor();
  await t.page.getByRole('button', { name: 'Cancel job' }).waitFor({ state: 'hidden' });
  // Every snapshot in the gallery, its picture loaded, with its t and α.
  const { snapshots } = (await t.d.api('/api/v1/jobs/1/snapshots')).body;
  assert.ok(snapshots.length >= 2, `${snapshots.length} snapshots`);
  await waitFor(() => t.page.$$eval('.gallery img', (imgs, n) => imgs.length === n && imgs.every((i) => i.complete && i.naturalWidth === 512),
    snapshots.length), 10000, 'the snapshot pictures');
  assert.equal(await t.page.locator('.gallery figcaption').first().textContent(), `t = 0 µs, α = ${Number(snapshots[0].alpha.toPrecision(4))}`);
  await screenshot(t.page, 'job');

  // A snapshot drawn again, larger and from the top; a bad slab is refused by name. The
  // first two answers are 202 (still being drawn; played by the browser): the picture is
  // asked for again after Retry-After, and shown.
  const render = (url) => url.pathname.endsWith('/render.png');
  let asked = 0;
  await t.page.route(render, (route) => (asked++ < 2
    ? route.fulfill({ status: 202, headers: { 'Retry-After': '1' }, contentType: 'application/json',
      body: JSON.stringify({ status: 'drawing', message: 'the picture is being drawn', retry_after_s: 1 }) })
    : route.continue()));
  await t.page.locator('.gallery .thumb').first().click();
  const dialog = t.page.getByRole('dialog');
  const big = dialog.locator('img');
  const loaded = () => big.evaluate((i) => i.complete && i.naturalWidth === 800);
  await waitFor(loaded, 10000, 'the frame drawn at 800 px');
  assert.ok(asked >= 3, `asked ${asked} times`);  // the daemon itself may answer 202 too
  await t.page.unroute(render);
  const iso = await big.getAttribute('src');
  await dialog.getByLabel('View').selectOption('top');
  await waitFor(async () => (await big.getAttribute('src')) !== iso && loaded(), 10000, 'the top view');
  await screenshot(t.page, 'frame');
  await dialog.getByLabel('Slab').fill('-1');
  await dialog.getByLabel('Slab').press('Tab');
  await dialog.locator('#frame-error', { hasText: 'slab' }).waitFor();
  await t.page.keyboard.press('Escape');
  await dialog.waitFor({ state: 'detached' });

  const downloaded = t.page.waitForEvent('download');
  await t.page.getByRole('button', { name: 'Series CSV' }).click();
  const csv = await downloaded;
  assert.equal(csv.suggestedFilename(), 'job-1-series.csv');
  assert.match(readFileSync(await csv.path(), 'utf8'), /^t_s,step,alpha,/);
  const summary = t.page.waitForEvent('download');
  await t.page.getByRole('button', { name: 'Summary JSON' }).click();
  assert.equal(JSON.parse(readFileSync(await (await summary).path(), 'utf8')).alpha_final, job.summary.alpha_final);
  assert.deepEqual(t.page.errors, []);
});

test('the jobs table follows running jobs live, without a reload', async () => {
  const a = await t.d.submit({ ...SMALL, set: { ...SMALL.set, 'alignment.field_T': 0.5, name: 'half-tesla' } });
  // b runs long enough (2 us of stage 2) for several progress events also on a busy machine.
  const b = await t.d.submit({ ...SMALL, set: { ...SMALL.set, 'alignment.duration_us': 2, name: 'one-tesla' } });
  await t.d.waitState(a.id, 'running');
  await t.page.goto(`${t.d.url}/#/jobs`);
  await t.page.evaluate(() => { window.notReloaded = true; });
  const row = t.page.locator(`tr[data-id="${b.id}"]`);
  await row.locator('.badge', { hasText: 'queued' }).waitFor();

  // b starts when a ends; its progress bar moves while it runs.
  const seen = new Set();
  let shot = false;
  await waitFor(async () => {
    const state = await row.locator('.badge').textContent();
    if (state === 'running') {
      seen.add(await row.locator('progress').getAttribute('value'));
      if (!shot && seen.size > 1) {
        await screenshot(t.page, 'jobs');
        shot = true;
      }
    }
    return state === 'succeeded';
  }, 60000, `job ${b.id} succeeded in the table`);
  assert.ok(seen.size >= 2, `progress values seen while running: ${[...seen]}`);
  assert.equal(await row.locator('td').nth(4).textContent(), String(Number((await t.d.api(`/api/v1/jobs/${b.id}`)).body.alpha.toPrecision(4))));
  await t.page.locator(`tr[data-id="${a.id}"] .badge`, { hasText: 'succeeded' }).waitFor();

  // A job submitted elsewhere shows up by itself; the filter narrows the table.
  const c = await t.d.submit({ ...SMALL, set: { ...SMALL.set, 'alignment.duration_us': 100, name: 'to-cancel' } });
  await t.page.locator(`tr[data-id="${c.id}"]`).waitFor({ timeout: 10000 });
  await t.page.getByLabel('State').selectOption('succeeded');
  await t.page.waitForURL(/#\/jobs\?state=succeeded$/);
  await waitFor(async () => (await t.page.locator('tbody tr').count()) === 3, 5000, 'the 3 succeeded jobs');
  assert.equal(await t.page.locator(`tr[data-id="${c.id}"]`).count(), 0);
  await t.page.getByLabel('State').selectOption('failed');
  await t.page.getByText('No failed jobs.').waitFor();
  assert.equal(await t.page.evaluate(() => window.notReloaded), true);

  // Cancel from the job's page: a running job answers 202 (played by the browser here, so
  // that the job runs on meanwhile), the button says "Cancelling…" until the job's event
  // stream brings its end (the real cancel, sent past the browser).
  await t.page.goto(`${t.d.url}/#/jobs/${c.id}`);
  await t.page.locator('h1 .badge', { hasText: 'running' }).waitFor({ timeout: 30000 });
  const running = (await t.d.api(`/api/v1/jobs/${c.id}`)).body;
  await t.page.route('**/api/v1/jobs/*/cancel', (route) => route.fulfill({ status: 202, contentType: 'application/json',
    body: JSON.stringify({ ...running, cancel_requested: true }) }), { times: 1 });
  await t.page.getByRole('button', { name: 'Cancel job' }).click();
  const cancelling = t.page.getByRole('button', { name: 'Cancelling…' });
  await cancelling.waitFor();
  assert.equal(await cancelling.isDisabled(), true);
  assert.equal(await t.page.locator('h1 .badge').textContent(), 'running');
  assert.equal((await t.d.api(`/api/v1/jobs/${c.id}/cancel`, { method: 'POST' })).status, 202);
  await t.page.locator('h1 .badge', { hasText: 'cancelled' }).waitFor();
  await cancelling.waitFor({ state: 'hidden' });
  assert.equal((await t.d.api(`/api/v1/jobs/${c.id}`)).body.state, 'cancelled');
  assert.deepEqual(t.page.errors, []);
});

test('validation errors appear at the fields their paths name', async () => {
  await t.page.goto(`${t.d.url}/#/submit`);
  await t.page.getByLabel('Field B').fill('-1');
  await t.page.getByLabel('Particles N').fill('0');
  await t.page.getByRole('button', { name: 'Submit' }).click();
  const fieldError = t.page.locator('#f-alignment-field_T-error');
  await fieldError.filter({ hasText: 'must be in [0, 100]' }).waitFor();
  assert.equal(await t.page.getByLabel('Field B').getAttribute('aria-invalid'), 'true');
  assert.equal(await t.page.evaluate(() => document.activeElement.id), 'f-alignment-field_T', 'focus on the first bad field');
  assert.match(await t.page.locator('#f-particles-count-error').textContent(), /1/);
  assert.equal(await t.page.getByLabel('Friction μ').getAttribute('aria-invalid'), null);
  await screenshot(t.page, 'submit-error');

  // The full JSON keeps the edits; errors there are listed under it with their paths.
  await t.page.getByRole('button', { name: 'Full JSON' }).click();
  const editor = t.page.getByLabel('Full spec');
  const spec = JSON.parse(await editor.inputValue());
  assert.equal(spec.alignment.field_T, -1);
  spec.alignment.field_T = 1;
  spec.particles.count = 100;
  spec.material.friction = 2;
  await editor.fill(JSON.stringify(spec, null, 2));
  await t.page.getByRole('button', { name: 'Submit' }).click();
  await t.page.locator('#spec-json-error li', { hasText: '/material/friction' }).waitFor();
  assert.equal((await t.d.api('/api/v1/jobs')).body.total, 4, 'nothing was submitted');
  assert.deepEqual(t.page.errors, []);
});

test('two jobs compared: their α(t) overlaid and the parameters that differ highlighted', async () => {
  await t.page.goto(`${t.d.url}/#/compare`);
  await t.page.getByLabel('#2 half-tesla').check();
  await t.page.getByLabel('#3 one-tesla').check();
  await t.page.waitForURL(/#\/compare\?ids=2,3$/);
  const plot = 'figure[aria-label="α(t)"] canvas';
  await t.page.locator(plot).waitFor();
  await waitFor(async () => (await countColour(t.page, plot, BLUE)) > 100 && (await countColour(t.page, plot, RED)) > 100, 5000, 'two curves');
  const field = t.page.locator('table.params tr', { has: t.page.locator('th', { hasText: /^alignment\.field_T/ }) });
  assert.match(await field.getAttribute('class'), /differs/);
  assert.deepEqual(await field.locator('td').allTextContents(), ['0.5', '1']);
  const friction = t.page.locator('table.params tr', { has: t.page.locator('th', { hasText: /^material\.friction$/ }) });
  assert.equal(await friction.getAttribute('class'), null);
  await screenshot(t.page, 'compare');
  await t.page.getByLabel('Only parameters that differ').check();
  await friction.waitFor({ state: 'detached' });
  assert.ok(await field.isVisible());
  assert.deepEqual(t.page.errors, []);
});

// The sweep views against a real magalignd running a small sweep: the list follows it, its
// page plots α_final against the field with its table matching the API, the jobs link back
// to it; two curves for two axes; categories for a non-numeric axis; cancel.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { countColour, dashboard, screenshot, SMALL, waitFor } from './harness.mjs';

const BLUE = [31, 119, 180];  // the first colour of web/js/plots.js
const RED = [214, 39, 40];    // the second
const PLOT = 'figure[aria-label^="α_final against"] canvas';
// A curve of colour on the plot: at least min pixels (two markers alone have about 100).
const drawn = async (colour, what, min = 150) => {
  await t.page.locator(PLOT).waitFor();
  await waitFor(async () => (await countColour(t.page, PLOT, colour)) > min, 5000, what);
};
const fmt = (x) => (x === null ? '–' : String(Number(x.toPrecision(4))));  // web/js/dom.js fmtNumber
const t = dashboard();

async function submitSweep(body) {
  const r = await t.d.api('/api/v1/sweeps', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  assert.equal(r.status, 201, JSON.stringify(r.body));
  return r.body;
}

test('a sweep is followed live from the list to its plot and table', async () => {
  await t.page.goto(`${t.d.url}/#/sweeps`);
  await t.page.getByText('No sweeps yet').waitFor();
  const sweep = await submitSweep({ name: 'field', base: SMALL,
    axes: [{ path: 'alignment.field_T', values: [0.2, 1.0] }, { path: 'seed', values: [1, 2] }] });
  await t.page.reload();
  const row = t.page.locator(`tr[data-id="${sweep.id}"]`);
  await row.waitFor();
  assert.match(await row.locator('td').nth(3).textContent(), /^[0-3] of 4$/);

  // From the list to the sweep by keyboard; the page follows it until every point is done.
  await row.getByRole('link').focus();
  await t.page.keyboard.press('Enter');
  await t.page.waitForURL(new RegExp(`#/sweeps/${sweep.id}$`));
  await t.page.evaluate(() => { window.notReloaded = true; });
  await t.page.locator('h1 .badge', { hasText: 'finished' }).waitFor({ timeout: 60000 });
  const done = (await t.d.api(`/api/v1/sweeps/${sweep.id}`)).body;
  assert.equal(done.counts.succeeded, 4);
  assert.equal(done.packings.run, 2);
  await t.page.locator('dd', { hasText: /^4 of 4$/ }).waitFor();
  await t.page.locator('dd', { hasText: /^2 of 2$/ }).waitFor();
  assert.equal(await t.page.evaluate(() => window.notReloaded), true);

  // The table holds the API's means and deviations, and links every job.
  const rows = t.page.locator('table.points tbody tr');
  assert.equal(await rows.count(), 2);
  for (const [i, r] of done.table.entries()) {
    const cells = await rows.nth(i).locator('td').allTextContents();
    assert.deepEqual(cells.slice(0, 5), [fmt(r.values['alignment.field_T']), '2 of 2', '2', fmt(r.alpha_final_mean), fmt(r.alpha_final_std)]);
    assert.deepEqual(await rows.nth(i).getByRole('link').evaluateAll((as) => as.map((a) => a.getAttribute('href'))),
      r.job_ids.map((id) => `#/jobs/${id}`));
  }
  // Markers, lines and whiskers are on the canvas; 0.2 … 1 T is less than a decade: linear.
  await drawn(BLUE, 'the α_final curve');
  assert.equal(await t.page.getByRole('button', { name: 'linear' }).getAttribute('aria-pressed'), 'true');
  await screenshot(t.page, 'sweep');
  await t.page.getByRole('button', { name: 'log' }).click();
  assert.equal(await t.page.getByRole('button', { name: 'log' }).getAttribute('aria-pressed'), 'true');
  await drawn(BLUE, 'the curve on a log scale');
  assert.equal(await t.page.getByRole('button', { name: 'Cancel sweep' }).isVisible(), false);

  const downloaded = t.page.waitForEvent('download');
  await t.page.getByRole('button', { name: 'Table CSV' }).click();
  const csv = await downloaded;
  assert.equal(csv.suggestedFilename(), `sweep-${sweep.id}.csv`);

  // The jobs link to their sweep, and the list shows it finished.
  await t.page.goto(`${t.d.url}/#/jobs/${done.jobs[0].id}`);
  await t.page.getByRole('link', { name: `sweep #${sweep.id}` }).click();
  await t.page.waitForURL(new RegExp(`#/sweeps/${sweep.id}$`));
  await t.page.goto(`${t.d.url}/#/jobs`);
  await t.page.locator(`tr[data-id="${done.jobs[3].id}"]`).getByRole('link', { name: `sweep #${sweep.id}` }).waitFor();
  await t.page.getByRole('link', { name: 'Sweeps', exact: true }).click();
  await row.locator('.badge', { hasText: 'finished' }).waitFor();
  assert.equal(await row.locator('td').nth(3).textContent(), '4 of 4');
  await screenshot(t.page, 'sweeps');
  assert.deepEqual(t.page.errors, []);
});

test('two axes besides the seed give a curve per value of the second; cancel stops a sweep', async () => {
  // Both axes are of stage 2, so the four points share one packing.
  const sweep = await submitSweep({ name: 'field × duration', base: SMALL,
    axes: [{ path: 'alignment.field_T', values: [0.05, 1.0] }, { path: 'alignment.duration_us', values: [0.3, 0.5] }] });
  await t.page.goto(`${t.d.url}/#/sweeps/${sweep.id}`);
  await t.page.locator('h1 .badge', { hasText: 'finished' }).waitFor({ timeout: 60000 });
  assert.deepEqual(await t.page.locator('.u-legend .u-series .u-label').allTextContents(),
    ['alignment.field_T', 'duration_us = 0.3', 'duration_us = 0.5']);
  await drawn(BLUE, 'the first curve');
  await drawn(RED, 'the second curve');
  // 0.05 … 1 T spans more than a decade: a log scale at first.
  assert.equal(await t.page.getByRole('button', { name: 'log' }).getAttribute('aria-pressed'), 'true');
  await screenshot(t.page, 'sweep-two-axes');

  const long = await submitSweep({ name: 'to cancel', base: { ...SMALL, set: { ...SMALL.set, 'alignment.duration_us': 100 } },
    axes: [{ path: 'seed', values: [1, 2] }] });
  await t.page.goto(`${t.d.url}/#/sweeps/${long.id}`);
  await t.page.getByText('Only the seed varies').waitFor();
  await t.d.waitState(long.jobs[0].id, 'running');
  await t.page.getByRole('button', { name: 'Cancel sweep' }).click();
  await t.page.locator('h1 .badge', { hasText: 'finished' }).waitFor();
  await t.page.locator('.view-head button.danger').waitFor({ state: 'hidden' });
  assert.equal((await t.d.api(`/api/v1/sweeps/${long.id}`)).body.counts.cancelled, 2);
  await t.page.locator('table.points tbody td', { hasText: /^2 of 2$/ }).waitFor();
  assert.deepEqual(t.page.errors, []);
});

test('a non-numeric axis is plotted as categories; an unknown sweep is an error', async () => {
  // Played by the browser: packing clumps takes a while.
  const shapes = ['sphere', 'dimer', 'rod'];
  const row = (shape, i) => ({ values: { 'particles.shape': shape }, job_ids: [i + 1], n_jobs: 1, n_finished: 1, n_succeeded: 1,
    alpha_final: [0.5 + 0.1 * i], alpha_final_mean: 0.5 + 0.1 * i, alpha_final_std: i ? 0.03 : null });
  const fake = { id: 99, name: 'shapes', created_at: new Date().toISOString(), state: 'finished', progress: 1,
    axes: [{ path: 'particles.shape', values: shapes }], base: {}, counts: { queued: 0, running: 0, succeeded: 3, failed: 0, cancelled: 0 },
    packings: { planned: 3, run: 3 }, jobs: shapes.map((s, i) => ({ id: i + 1, state: 'succeeded', progress: 1, values: [s], packing_from: null, alpha_final: 0.5 + 0.1 * i })),
    table: shapes.map(row) };
  await t.page.route('**/api/v1/sweeps/99', (route) => route.fulfill({ contentType: 'application/json', body: JSON.stringify(fake) }));
  await t.page.goto(`${t.d.url}/#/sweeps/99`);
  await drawn(BLUE, 'the markers and whiskers', 100);
  assert.equal(await t.page.getByRole('button', { name: 'log' }).isVisible(), false);
  assert.deepEqual(await t.page.locator('table.points tbody tr td:first-child').allTextContents(), shapes);
  await screenshot(t.page, 'sweep-categories');
  await t.page.unroute('**/api/v1/sweeps/99');
  await t.page.goto(`${t.d.url}/#/sweeps/1000`);
  await t.page.getByText('no sweep 1000').waitFor();
  assert.deepEqual(t.page.errors, []);
});

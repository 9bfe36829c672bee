// The 3D view of a job's frames (web/js/viewer.js) in Chromium with WebGL on SwiftShader,
// against a real magalignd: it draws coloured spheres (read back from the canvas), a drag
// turns the view, the slider moves to another frame (α label and colours change), a click
// picks a sphere, a bad frame number shows an error and keeps the picture, and the pole
// figure of the frame is shown beside it. Screenshots go to ARTIFACTS (docs/dashboard.md).
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { dashboard, screenshot, waitFor } from './harness.mjs';

const t = dashboard([], { webgl: true });

// A job whose moments turn to the field within 0.1 us: frame 0 has alpha about 0.5, the last
// about 0.99 (tests/server/daemon_harness.hpp, aligned_spec).
const ALIGNED = { name: 'viewer', seed: 3, particles: { count: 60 }, container: { side_d: 6, initial_height_d: 10 },
  packing: { settle_max_us: 5 }, alignment: { field_T: 100, duration_us: 0.1 }, output: { snapshot_count: 4 } };

// The canvas as pixels: counts of coloured (sphere) pixels, yellow ones (cos phi near +1),
// purple-blue ones (cos phi at most about 0.3), and a coarse fingerprint of the picture.
function canvasPixels(page) {
  return page.$eval('canvas.viewer-canvas', (c) => {
    const copy = document.createElement('canvas');
    copy.width = c.width;
    copy.height = c.height;
    const g = copy.getContext('2d');
    g.drawImage(c, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let coloured = 0, yellow = 0, blue = 0, sample = null, near = Infinity;
    const print = [];
    for (let i = 0; i < d.length; i += 4) {
      const [r, gr, b] = [d[i], d[i + 1], d[i + 2]];
      const max = Math.max(r, gr, b), min = Math.min(r, gr, b);
      if (max - min > 60) {
        coloured++;
        const [x, y] = [(i / 4) % c.width, Math.floor(i / 4 / c.width)];
        const dist = Math.hypot(x - c.width / 2, y - c.height / 2);
        if (r < 150 && gr > 60 && dist < near) [sample, near] = [[x, y], dist];  // a sphere near the middle
      }
      if (r > 150 && gr > 150 && b < 110) yellow++;
      if (b > r + 40 && b > 80 && gr < 150) blue++;
      if ((i / 4) % 997 === 0) print.push(r + gr + b);
    }
    return { coloured, yellow, blue, print, total: c.width * c.height, width: c.width, cssWidth: c.clientWidth, sample };
  });
}

const changed = (a, b) => a.print.filter((v, i) => Math.abs(v - b.print[i]) > 30).length / a.print.length;

test('the 3D view draws the frames, turns with a drag, follows the slider, picks a sphere and says when a frame is missing', async () => {
  const job = await t.d.submit(ALIGNED);
  await t.d.waitState(job.id, 'succeeded');
  const { snapshots } = (await t.d.api(`/api/v1/jobs/${job.id}/snapshots`)).body;
  assert.ok(snapshots.length >= 3, `${snapshots.length} snapshots`);
  const last = snapshots.at(-1);
  const label = (s) => `α = ${Number(s.alpha.toPrecision(4))}`;

  // From the jobs table's 3D link: the latest frame, coloured spheres, yellow all over.
  await t.page.goto(`${t.d.url}/#/jobs`);
  await t.page.getByRole('link', { name: `3D view of job ${job.id}` }).click();
  const viewer = t.page.locator('.viewer');
  await viewer.locator('.viewer-label', { hasText: label(last) }).waitFor({ timeout: 20000 });
  const first = await waitFor(async () => {
    const p = await canvasPixels(t.page);
    return p.coloured > 0.02 * p.total && p;
  }, 10000, 'coloured spheres on the canvas');
  assert.ok(first.yellow > 0.5 * first.coloured, `${first.yellow} yellow of ${first.coloured} coloured pixels`);
  assert.equal(await t.page.locator('#viewer-time').getAttribute('max'), String(snapshots.length - 1));
  // The pole figure of the same frame beside it.
  await waitFor(() => t.page.$eval('img.viewer-pole', (i) => i.complete && i.naturalWidth === 1200), 10000, 'the pole figure');
  await screenshot(t.page, 'viewer');
  await viewer.screenshot({ path: `${process.env.ARTIFACTS}/viewer-only.png` });

  // A drag turns the bed: the picture changes, the spheres stay.
  const box = await t.page.locator('canvas.viewer-canvas').boundingBox();
  await t.page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await t.page.mouse.down();
  await t.page.mouse.move(box.x + box.width / 2 + 180, box.y + box.height / 2 + 60, { steps: 8 });
  await t.page.mouse.up();
  const turned = await canvasPixels(t.page);
  assert.ok(changed(first, turned) > 0.05, `${(100 * changed(first, turned)).toFixed(1)} % of the samples changed`);
  assert.ok(turned.coloured > 0.02 * turned.total);
  // The top view preset changes it again.
  await viewer.getByRole('button', { name: 'top' }).click();
  assert.ok(changed(turned, await canvasPixels(t.page)) > 0.05, 'the top view looks different');
  await viewer.getByRole('button', { name: 'iso' }).click();

  // A click on a sphere names it.
  const here = await canvasPixels(t.page);
  assert.ok(here.sample, 'a sphere pixel to click');
  const scale = here.cssWidth / here.width;
  const now = await t.page.locator('canvas.viewer-canvas').boundingBox();
  await t.page.mouse.click(now.x + here.sample[0] * scale + 0.5, now.y + here.sample[1] * scale + 0.5);
  await viewer.locator('.viewer-pick', { hasText: /^Sphere \d+ of body \d+: cos φ = -?[\d.]+/ }).waitFor();

  // The slider to the first frame: its alpha, and the colours of random axes.
  await t.page.locator('#viewer-time').focus();
  await t.page.keyboard.press('Home');
  await viewer.locator('.viewer-label', { hasText: label(snapshots[0]) }).waitFor();
  const early = await canvasPixels(t.page);
  assert.ok(early.coloured > 0.02 * early.total);
  assert.ok(early.yellow < 0.5 * first.yellow, `${early.yellow} yellow pixels at t = 0, ${first.yellow} at the end`);
  assert.ok(early.blue > 0.1 * early.coloured, `${early.blue} purple-blue pixels of ${early.coloured} at t = 0`);

  // A frame that is not there: the daemon's reason over the picture, which stays.
  await t.page.locator('#viewer-frame').fill('99');
  await t.page.locator('#viewer-frame').press('Enter');
  await viewer.locator('.viewer-error', { hasText: `Frame 99: job ${job.id} has no frame "99"` }).waitFor();
  assert.ok((await canvasPixels(t.page)).coloured > 0.02 * early.total, 'the last frame stays on the canvas');
  assert.ok(await viewer.locator('.viewer-label', { hasText: label(snapshots[0]) }).isVisible());
  // And from the address: the error, not an empty canvas without a word.
  await t.page.goto(`${t.d.url}/#/jobs/${job.id}?frame=${snapshots.length + 5}`);
  await t.page.locator('.viewer-error', { hasText: `Frame ${snapshots.length + 5}: job ${job.id} has no frame` }).waitFor();
  await t.page.locator('.viewer').screenshot({ path: `${process.env.ARTIFACTS}/viewer-bad-frame.png` });
  // A good one from the address.
  await t.page.goto(`${t.d.url}/#/jobs/${job.id}?frame=1`);
  await t.page.locator('.viewer-label', { hasText: label(snapshots[1]) }).waitFor();
  assert.deepEqual(t.page.errors, []);
});

test('the 3D view of a queued job shows its frames as they arrive, without a reload', async () => {
  // One worker: the second job waits while the first (long) runs, so its page opens before
  // it has frames; then the first is cancelled.
  const first = await t.d.submit({ ...ALIGNED, name: 'ahead', alignment: { field_T: 1, duration_us: 1000 } });
  const job = await t.d.submit({ ...ALIGNED, name: 'followed', alignment: { field_T: 100, duration_us: 0.2 } });
  await t.page.goto(`${t.d.url}/#/jobs/${job.id}?view=3d`);
  const viewer = t.page.locator('.viewer');
  await viewer.locator('.viewer-label', { hasText: 'The 3D view begins with stage 2.' }).waitFor();
  assert.equal((await t.d.api(`/api/v1/jobs/${job.id}/snapshots`)).body.snapshots.length, 0, 'no frames when the page opened');
  await t.page.evaluate(() => { window.notReloaded = true; });
  assert.equal((await t.d.api(`/api/v1/jobs/${first.id}/cancel`, { method: 'POST' })).body.id, first.id);
  await t.d.waitState(first.id, 'cancelled');
  await t.d.waitState(job.id, 'succeeded');
  const { snapshots } = (await t.d.api(`/api/v1/jobs/${job.id}/snapshots`)).body;
  assert.ok(snapshots.length >= 3, `${snapshots.length} snapshots`);
  await viewer.locator('.viewer-label', { hasText: `α = ${Number(snapshots.at(-1).alpha.toPrecision(4))}` }).waitFor();
  assert.equal(await t.page.locator('#viewer-time').getAttribute('max'), String(snapshots.length - 1));
  assert.equal(await t.page.locator('#viewer-time').inputValue(), String(snapshots.length - 1));
  assert.ok(await t.page.evaluate(() => window.notReloaded === true), 'the page was not reloaded');
  assert.deepEqual(t.page.errors, []);
});

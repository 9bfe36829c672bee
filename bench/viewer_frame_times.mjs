// Frame times of the dashboard's 3D view (web/js/viewer.js) with many spheres, in Debian's
// headless Chromium with WebGL on SwiftShader (the CPU: a floor for any GPU). A real
// magalignd runs one small job; its frame is answered by a synthetic bed of N spheres on a
// cubic lattice with random moments, and the view spins (the animation loop of its Spin
// button) while requestAnimationFrame intervals are recorded.
//   MAGALIGND=build/server/magalignd WEB_ROOT=web ARTIFACTS=/tmp/v node bench/viewer_frame_times.mjs [N...]
// Prints, per N: the time from the frame's request to the first picture, and the mean,
// median and 95th percentile frame time over 5 s of spinning.
import { Daemon, openBrowser } from '../tests/web/harness.mjs';

const counts = process.argv.slice(2).map(Number).filter((n) => n > 0);
const SPIN_MS = 5000;

// A frame in the format of GET /jobs/{id}/frames/{n} (docs/rendering.md), the colour table
// taken from a real one.
function latticeFrame(n, table) {
  const side = Math.ceil(Math.cbrt(n));
  const buf = new ArrayBuffer(88 + 1024 + 36 * n);
  const v = new DataView(buf);
  new Uint8Array(buf, 0, 8).set([...'MAGVIEW1'].map((c) => c.charCodeAt(0)));
  v.setUint32(8, n, true);
  v.setUint32(12, 2, true);
  [0, 1e-7, 0, side, side, 0, 0, 1, 1e-6].forEach((x, k) => v.setFloat64(16 + 8 * k, x, true));
  new Uint8Array(buf, 88, 1024).set(table);
  const at = 1112;
  const centre = new Float32Array(buf, at, 3 * n), moment = new Float32Array(buf, at + 12 * n, 3 * n);
  const radius = new Float32Array(buf, at + 24 * n, n), cos = new Float32Array(buf, at + 28 * n, n);
  const body = new Int32Array(buf, at + 32 * n, n);
  let seed = 1;
  const rnd = () => ((seed = (seed * 48271) % 2147483647) / 2147483647);
  for (let i = 0; i < n; i++) {
    centre.set([0.5 + (i % side), 0.5 + (Math.floor(i / side) % side), 0.5 + Math.floor(i / side / side)], 3 * i);
    const z = 2 * rnd() - 1, a = 2 * Math.PI * rnd(), s = Math.sqrt(1 - z * z);
    moment.set([s * Math.cos(a), s * Math.sin(a), z], 3 * i);
    radius[i] = 0.5;
    cos[i] = z;
    body[i] = i;
  }
  return Buffer.from(buf);
}

const d = new Daemon();
await d.start();
const { browser, page } = await openBrowser({ webgl: true });
try {
  const job = await d.submit({ preset: 'quick', set: { 'particles.count': 60, 'alignment.duration_us': 0.05 } });
  await d.waitState(job.id, 'succeeded');
  const real = Buffer.from(await (await fetch(`${d.url}/api/v1/jobs/${job.id}/frames/0`)).arrayBuffer());
  const table = real.subarray(88, 88 + 1024);
  console.log(`Chromium ${browser.version()}, WebGL: ${await page.evaluate(() => {
    const g = document.createElement('canvas').getContext('webgl2');
    const ext = g.getExtension('WEBGL_debug_renderer_info');
    return ext ? g.getParameter(ext.UNMASKED_RENDERER_WEBGL) : g.getParameter(g.RENDERER);
  })}; canvas ${await page.evaluate(() => `${innerWidth} x ${innerHeight}`)} window`);
  for (const n of counts.length ? counts : [1000, 8000, 64000]) {
    const body = latticeFrame(n, table);
    await page.unroute('**/frames/*');
    await page.route('**/frames/*', (route) => route.fulfill({ status: 200, contentType: 'application/octet-stream', body }));
    const asked = Date.now();
    await page.goto(`${d.url}/#/jobs/${job.id}?view=3d&n=${n}`);
    await page.locator('.viewer-label', { hasText: `${n} spheres` }).waitFor({ timeout: 600000 });
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    const first = Date.now() - asked;
    await page.getByRole('button', { name: 'Spin' }).click();
    const times = await page.evaluate((ms) => new Promise((resolve) => {
      const out = [];
      let last = performance.now();
      const end = last + ms;
      const tick = (now) => {
        out.push(now - last);
        last = now;
        if (now < end) requestAnimationFrame(tick);
        else resolve(out.slice(1));
      };
      requestAnimationFrame(tick);
    }), SPIN_MS);
    await page.getByRole('button', { name: 'Spin' }).click();
    times.sort((a, b) => a - b);
    const mean = times.reduce((a, b) => a + b, 0) / times.length;
    const q = (p) => times[Math.min(times.length - 1, Math.floor(p * times.length))];
    console.log(`${n} spheres: first picture ${(first / 1000).toFixed(2)} s after the page was asked for; ` +
      `${times.length} frames in ${SPIN_MS / 1000} s spinning: mean ${mean.toFixed(1)} ms (${(1000 / mean).toFixed(1)} fps), ` +
      `median ${q(0.5).toFixed(1)} ms, 95th percentile ${q(0.95).toFixed(1)} ms`);
    await page.screenshot({ path: `${process.env.ARTIFACTS}/viewer-${n}.png` });
  }
} finally {
  await browser.close();
  await d.cleanup();
}

// Browser tests of the dashboard: a real magalignd on a free loopback port with a
// temporary database and the web root, driven by Debian's chromium through playwright-core.
// CTest passes MAGALIGND, WEB_ROOT and ARTIFACTS (the folder for screenshots).
import { execFileSync, spawn } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { after, before } from 'node:test';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

const env = (name) => {
  if (!process.env[name]) throw new Error(`${name} is not set (run through ctest)`);
  return process.env[name];
};
export const WEB_ROOT = env('WEB_ROOT');
const ARTIFACTS = env('ARTIFACTS');
if (!['uPlot.esm.js', 'three.module.js', 'OrbitControls.js'].every((f) => existsSync(join(WEB_ROOT, 'vendor', f))))
  throw new Error(`${WEB_ROOT}/vendor is missing: the build (target web_assets) copies it from node_modules`);

// A small job: about 2 s of one core.
export const SMALL = { preset: 'quick', set: { 'particles.count': 100, 'alignment.duration_us': 0.5 } };

export async function waitFor(f, timeoutMs, what) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    const v = await f();
    if (v) return v;
    if (Date.now() > deadline) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

export class Daemon {
  // args: more flags for magalignd, e.g. ['--auth', 'on'].
  constructor(args = []) {
    this.dir = mkdtempSync(join(tmpdir(), 'magalign-web-'));
    this.port = 0;
    this.args = args;
  }

  // `magalignd user add NAME ...` on this daemon's database: the token it prints once.
  addUser(name, ...flags) {
    const out = execFileSync(env('MAGALIGND'), ['user', 'add', name, ...flags, '--db', join(this.dir, 't.db')]);
    return out.toString().split('\n')[0];
  }

  // Starts (or restarts on the same port and database) and waits until it listens.
  async start() {
    const portFile = join(this.dir, 'port');
    rmSync(portFile, { force: true });
    this.proc = spawn(env('MAGALIGND'), ['--listen', `127.0.0.1:${this.port}`, '--port-file', portFile,
      '--db', join(this.dir, 't.db'), '--web-root', WEB_ROOT, '--workers', '1', ...this.args], { stdio: ['ignore', 'ignore', 'inherit'] });
    const exited = new Promise((resolve) => this.proc.once('exit', resolve));
    this.exited = exited;
    await waitFor(() => existsSync(portFile) && readFileSync(portFile, 'utf8').endsWith('\n'), 10000, 'magalignd to listen');
    this.port = Number(readFileSync(portFile, 'utf8'));
    this.url = `http://127.0.0.1:${this.port}`;
  }

  async stop() {
    if (!this.proc || this.proc.exitCode !== null) return;
    this.proc.kill('SIGTERM');
    await this.exited;
  }

  // token: sent as Authorization: Bearer TOKEN when given.
  async api(path, options = {}, token) {
    const headers = { ...options.headers, ...(token ? { Authorization: `Bearer ${token}` } : {}) };
    const res = await fetch(this.url + path, { ...options, headers });
    return { status: res.status, body: await res.json() };
  }

  async submit(body, token) {
    const r = await this.api('/api/v1/jobs', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) }, token);
    if (r.status !== 201) throw new Error(`submit answered ${r.status}: ${JSON.stringify(r.body)}`);
    return r.body;
  }

  async waitState(id, state, timeoutMs = 60000, token) {
    return waitFor(async () => ((await this.api(`/api/v1/jobs/${id}`, {}, token)).body.state === state), timeoutMs, `job ${id} ${state}`);
  }

  async cleanup() {
    await this.stop();
    rmSync(this.dir, { recursive: true, force: true });
  }
}

// One browser and page on a laptop-sized window; uncaught errors and console errors are
// kept for the test to check (page.errors), but not the browser's own line for every
// answer >= 400 (the tests provoke some). webgl: WebGL on the CPU (SwiftShader), for the
// 3D view.
export async function openBrowser({ webgl = false } = {}) {
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run',
      ...(webgl ? ['--use-angle=swiftshader', '--enable-unsafe-swiftshader'] : ['--disable-gpu'])],
  });
  const context = await browser.newContext({ viewport: { width: 1366, height: 900 }, acceptDownloads: true });
  const page = await context.newPage();
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  page.on('console', (m) => m.type() === 'error' && !m.text().startsWith('Failed to load resource') && page.errors.push(m.text()));
  return { browser, page };
}

export async function screenshot(page, name) {
  mkdirSync(ARTIFACTS, { recursive: true });
  await page.screenshot({ path: join(ARTIFACTS, `${name}.png`), fullPage: true });
}

// Pixels of a plot's canvas close to a colour: the curve has been drawn when there are many.
export function countColour(page, selector, [r, g, b]) {
  return page.$eval(selector, (canvas, [r, g, b]) => {
    const d = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4)
      if (Math.abs(d[i] - r) < 40 && Math.abs(d[i + 1] - g) < 40 && Math.abs(d[i + 2] - b) < 40 && d[i + 3] > 200) n++;
    return n;
  }, [r, g, b]);
}

// The daemon and browser page of one test file: started before its tests, gone after.
export function dashboard(args = [], browser = {}) {
  const t = { d: new Daemon(args) };
  before(async () => {
    await t.d.start();
    Object.assign(t, await openBrowser(browser));
  });
  after(async () => {
    await t.browser?.close();
    await t.d.cleanup();
  });
  return t;
}

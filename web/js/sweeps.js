// The sweeps table, and what it shares with the sweep's own page: how far a sweep is, and
// following its unfinished jobs' event streams (there is no stream per sweep).
import { apiJson, jobStreams, serially } from './api.js';
import { announce, fmtTime, h, isFinal, progressBar, stateBadge } from './dom.js';

const LIMIT = 50;  // every sweep in the list comes with all its jobs

// "3 of 4 (1 failed)": points (jobs) finished of all, from the jobs as last seen.
export function pointsFinished(sweep) {
  const done = sweep.jobs.filter((j) => isFinal(j.state)).length;
  const failed = sweep.jobs.filter((j) => j.state === 'failed').length;
  return `${done} of ${sweep.jobs.length}${failed ? ` (${failed} failed)` : ''}`;
}

export const packingsRun = (sweep) => `${sweep.packings.run} of ${sweep.packings.planned}`;

export const axesText = (sweep) => sweep.axes.map((a) => `${a.path} (${a.values.length})`).join(' × ');

// Follows the unfinished jobs of the sweeps, running ones first: a progress event moves the
// job's progress and its sweep's (the mean over the jobs, as the server computes it) in
// place and calls moved(sweep); a job changing state calls changed(), which should read the
// sweeps again and call the returned function with them.
export function sweepFollower(signal, { moved, changed }) {
  const byJob = new Map();  // job id -> [sweep, the job as in sweep.jobs]
  const follow = jobStreams(signal, (id, name, data) => {
    const entry = byJob.get(id);
    if (!entry || (name !== 'state' && name !== 'progress')) return;
    const [sweep, job] = entry;
    const was = job.state;
    Object.assign(job, { state: data.state, progress: data.progress });
    sweep.progress = sweep.jobs.reduce((sum, j) => sum + j.progress, 0) / sweep.jobs.length;
    moved(sweep);
    if (data.state !== was) changed();
  });
  return (sweeps) => {
    byJob.clear();
    for (const s of sweeps) for (const j of s.jobs) byJob.set(j.id, [s, j]);
    [...byJob.values()].map(([, j]) => j).filter((j) => !isFinal(j.state))
      .sort((a, b) => (b.state === 'running') - (a.state === 'running') || a.id - b.id)
      .forEach((j) => follow(j.id));
  };
}

export async function sweepsView(main, route, signal) {
  const body = h('div.table-wrap', { 'aria-busy': 'true' }, h('p.muted', {}, 'Loading sweeps…'));
  main.append(h('div.view-head', {}, h('h1', {}, 'Sweeps')), body);

  const rows = new Map();  // id -> its <tr>
  const tbody = h('tbody');
  const note = h('p.muted');
  const table = h('table.jobs', {},
    h('caption.visually-hidden', {}, 'Sweeps, newest first'),
    h('thead', {}, h('tr', {}, ['Sweep', 'State', 'Progress', 'Points finished', 'Packings run', 'Axes', 'Created']
      .map((c) => h('th', { scope: 'col' }, c)))),
    tbody);

  function fill(sweep) {
    let tr = rows.get(sweep.id);
    if (!tr) {
      tr = h('tr', { 'data-id': sweep.id }, h('td', {}, h('a', { href: `#/sweeps/${sweep.id}` }, `#${sweep.id} ${sweep.name}`)),
        ...Array.from({ length: 6 }, () => h('td')));
      rows.set(sweep.id, tr);
    }
    const values = [stateBadge(sweep.state), progressBar(sweep, 'sweep'), pointsFinished(sweep), packingsRun(sweep),
      axesText(sweep), fmtTime(sweep.created_at)];
    values.forEach((v, i) => tr.cells[i + 1].replaceChildren(v));
    return tr;
  }

  const follow = sweepFollower(signal, { moved: fill, changed: () => refresh().catch(() => {}) });

  const refresh = serially(async () => {
    const { sweeps } = await apiJson(`/api/v1/sweeps?limit=${LIMIT}`, { signal });
    body.removeAttribute('aria-busy');
    if (!sweeps.length) {
      body.replaceChildren(h('p.empty', {}, 'No sweeps yet. A sweep is submitted with ', h('code', {}, 'POST /api/v1/sweeps'),
        ' (docs/api.md).'));
      return;
    }
    for (const s of sweeps) {
      const before = rows.get(s.id)?.cells[1].textContent;
      if (before && before !== s.state) announce(`Sweep ${s.id} ${s.state}`);
    }
    const order = sweeps.map(fill);
    if (order.length !== tbody.rows.length || order.some((tr, i) => tbody.rows[i] !== tr)) tbody.replaceChildren(...order);
    if (!body.contains(table)) body.replaceChildren(table, note);
    note.textContent = sweeps.length === LIMIT ? `The newest ${LIMIT}.` : '';
    follow(sweeps);
  });

  await refresh();
  // A sweep submitted elsewhere sends no event: the list is read again every 5 s, as the
  // jobs table is.
  const timer = setInterval(() => refresh().catch(() => {}), 5000);
  signal.addEventListener('abort', () => clearInterval(timer));
}

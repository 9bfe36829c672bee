// The jobs table: filter by state; unfinished jobs follow their event streams (so a queued
// job's start arrives as its own state event), and the list is read again on every state
// change and every few seconds (new jobs).
import { apiJson, jobStreams, serially } from './api.js';
import { announce, isFinal, fmtDuration, fmtNumber, fmtTime, h, progressBar, stateBadge, sweepLink } from './dom.js';

const STATES = ['queued', 'running', 'succeeded', 'failed', 'cancelled'];
const LIMIT = 100;

export async function jobsView(main, route, signal) {
  const state = STATES.includes(route.params.get('state')) ? route.params.get('state') : '';
  const filter = h('select', { id: 'state-filter', onchange: (e) => { location.hash = e.target.value ? `#/jobs?state=${e.target.value}` : '#/jobs'; } },
    h('option', { value: '' }, 'all'), STATES.map((s) => h('option', { value: s }, s)));
  filter.value = state;
  const body = h('div.table-wrap', { 'aria-busy': 'true' }, h('p.muted', {}, 'Loading jobs…'));
  main.append(h('div.view-head', {}, h('h1', {}, 'Jobs'),
    h('div.tools', {}, h('label', { for: 'state-filter' }, 'State'), filter, h('a.button', { href: '#/submit' }, 'Submit a job'))), body);

  const jobs = new Map();  // id -> the job as last seen
  const rows = new Map();  // id -> its <tr>
  const tbody = h('tbody');
  const note = h('p.muted');
  const table = h('table.jobs', {},
    h('caption.visually-hidden', {}, 'Jobs, newest first'),
    h('thead', {}, h('tr', {}, ['Job', 'State', 'Stage', 'Progress', 'α', 'Created', 'Started', 'Finished', 'Duration', 'Sweep']
      .map((c) => h('th', { scope: 'col' }, c)))),
    tbody);

  function fill(job) {
    let tr = rows.get(job.id);
    if (!tr) {
      tr = h('tr', { 'data-id': job.id }, h('td.job-links', {}, h('a', { href: `#/jobs/${job.id}` }, `#${job.id} ${job.name || '(no name)'}`),
        h('a', { href: `#/jobs/${job.id}?view=3d`, 'aria-label': `3D view of job ${job.id}`, title: 'the 3D view of its frames' }, '3D')),
        ...Array.from({ length: 9 }, () => h('td')));
      rows.set(job.id, tr);
    }
    const values = [stateBadge(job.state), job.stage, progressBar(job), fmtNumber(job.alpha), fmtTime(job.created_at),
      fmtTime(job.started_at), fmtTime(job.finished_at), fmtDuration(job.started_at, job.finished_at), sweepLink(job)];
    values.forEach((v, i) => tr.cells[i + 1].replaceChildren(v));
    return tr;
  }

  const follow = jobStreams(signal, (id, name, data) => {
    const job = jobs.get(id);
    if (!job || (name !== 'state' && name !== 'progress')) return;
    const was = job.state;
    Object.assign(job, { state: data.state, stage: data.stage, progress: data.progress, alpha: data.alpha });
    fill(job);
    if (name !== 'state') return;
    if (isFinal(data.state)) announce(`Job ${id} ${data.state}`);
    // A stream's first event repeats the state the list showed: only a change calls for it again.
    if (data.state !== was) refresh().catch(() => {});
  });

  const refresh = serially(async () => {
    const list = await apiJson(`/api/v1/jobs?limit=${LIMIT}${state ? `&state=${state}` : ''}`, { signal });
    body.removeAttribute('aria-busy');
    if (list.total === 0) {
      body.replaceChildren(h('p.empty', {}, state ? `No ${state} jobs. ` : 'No jobs yet. ', h('a', { href: '#/submit' }, 'Submit one')));
      return;
    }
    jobs.clear();
    for (const j of list.jobs) jobs.set(j.id, j);
    for (const id of rows.keys()) if (!jobs.has(id)) rows.delete(id);
    // Rows are moved only when the order changed: a focused link keeps its focus.
    const order = list.jobs.map(fill);
    if (order.length !== tbody.rows.length || order.some((tr, i) => tbody.rows[i] !== tr)) tbody.replaceChildren(...order);
    if (!body.contains(table)) body.replaceChildren(table, note);
    note.textContent = list.total > list.jobs.length ? `The newest ${list.jobs.length} of ${list.total}.` : '';
    // Running jobs first, then queued ones about in the order they start (docs/api.md, fair
    // share): with more than the streams allow, those that move soonest are followed.
    list.jobs.filter((j) => !isFinal(j.state))
      .sort((x, y) => (y.state === 'running') - (x.state === 'running') || y.priority - x.priority || x.id - y.id)
      .forEach((j) => follow(j.id));
  });

  await refresh();
  const timer = setInterval(() => refresh().catch(() => {}), 5000);
  signal.addEventListener('abort', () => clearInterval(timer));
}

// One sweep: how far it is, live from its unfinished jobs' event streams (the sweep is read
// again when one of them changes state); α_final against the first axis other than the seed
// with ± its standard deviation over the seeds, one curve per value of the other axes; the
// table of points with their jobs, its CSV, cancel.
import { apiJson, download, serially } from './api.js';
import { announce, busy, cancelButton, fmtNumber, fmtTime, h, progressBar, reporting, stateBadge } from './dom.js';
import { errorBarPlot } from './plots.js';
import { axesText, packingsRun, pointsFinished, sweepFollower } from './sweeps.js';

const show = (v) => (typeof v === 'number' ? fmtNumber(v) : typeof v === 'string' ? v : JSON.stringify(v));
const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);

// The plot's data from the table: x over the first non-seed axis (sorted when numeric, else
// categories in the given order), one curve per combination of the other axes' values.
function curves(axes, table) {
  const [first, ...others] = axes;
  const numeric = first.values.every((v) => typeof v === 'number');
  const xValues = numeric ? [...new Set(first.values)].sort((a, b) => a - b) : first.values;
  const groups = new Map();  // the other axes' values (JSON) -> curve
  for (const row of table) {
    const key = JSON.stringify(others.map((a) => row.values[a.path]));
    if (!groups.has(key)) {
      groups.set(key, { label: others.map((a) => `${a.path.split('.').pop()} = ${show(row.values[a.path])}`).join(', ') || 'α_final',
        means: xValues.map(() => null), errs: xValues.map(() => null) });
    }
    const curve = groups.get(key);
    const i = xValues.findIndex((x) => same(x, row.values[first.path]));
    curve.means[i] = row.alpha_final_mean;
    curve.errs[i] = row.alpha_final_std;
  }
  const positive = numeric && xValues[0] > 0;
  return {
    path: first.path,
    xs: numeric ? xValues : xValues.map((_, i) => i),
    categories: numeric ? null : xValues.map(show),
    positive,
    decades: positive ? Math.log10(xValues.at(-1) / xValues[0]) : 0,
    curves: [...groups.values()],
  };
}

export async function sweepView(main, route, signal) {
  const id = route.id;
  const base = `/api/v1/sweeps/${id}`;
  let sweep = await busy(main, apiJson(base, { signal }));
  const axes = sweep.axes.filter((a) => a.path !== 'seed');

  const title = h('h1');
  const facts = h('dl.facts');
  const notice = h('p.error', { role: 'alert' });
  const act = reporting(notice);
  // The sweep is read again after a cancel rather than taken from its answer: a read that
  // one of the jobs' events started meanwhile may answer later, and must not win.
  const cancel = cancelButton('Cancel sweep', act, () => apiJson(`${base}/cancel`, { method: 'POST' }), () => read());
  const csv = h('button', { type: 'button', onclick: act(() => download(`${base}?format=csv`, `sweep-${id}.csv`)) }, 'Table CSV');

  let log = null;  // the x scale chosen with the buttons; null: log when the axis spans more than a decade
  const scaleButtons = ['linear', 'log'].map((s) => h('button.tab', { type: 'button', onclick: () => {
    log = s === 'log';
    drawPlot();
  } }, s));
  const scale = h('div.tools', { role: 'group', 'aria-label': 'x scale' }, h('span', {}, 'x scale'), scaleButtons);
  const plotBox = h('div');
  const tableBox = h('div.table-wrap');

  main.append(
    h('div.view-head', {}, title, h('div.tools', {}, csv, cancel)),
    facts, notice,
    h('section', { 'aria-labelledby': 'h-plot' }, h('h2', { id: 'h-plot' }, 'α_final'), scale, plotBox),
    h('section', { 'aria-labelledby': 'h-points' }, h('h2', { id: 'h-points' }, 'Points'), tableBox));

  function drawHead() {
    title.replaceChildren(`Sweep #${id} ${sweep.name} `, stateBadge(sweep.state));
    const rows = [['State', sweep.state], ['Progress', progressBar(sweep, 'sweep')], ['Points finished', pointsFinished(sweep)],
      ['Packings run', packingsRun(sweep)], ['Axes', axesText(sweep)], ['Created', fmtTime(sweep.created_at)]];
    facts.replaceChildren(...rows.map(([k, v]) => h('div', {}, h('dt', {}, k), h('dd', {}, v))));
    cancel.hidden = sweep.state === 'finished';
  }

  let plot = null;
  function drawPlot() {
    plot?.destroy();
    plot = null;
    scale.hidden = true;
    if (!axes.length) {
      plotBox.replaceChildren(h('p.muted', {}, 'Only the seed varies: the table has the one point.'));
      return;
    }
    if (sweep.table.every((r) => r.alpha_final_mean === null)) {
      plotBox.replaceChildren(h('p.empty', {}, 'The plot begins when the first point has succeeded.'));
      return;
    }
    const c = curves(axes, sweep.table);
    const useLog = c.positive && (log ?? c.decades > 1);
    scale.hidden = !c.positive;
    scaleButtons.forEach((b, i) => b.setAttribute('aria-pressed', String(i === Number(useLog))));
    plotBox.replaceChildren();
    const overSeeds = sweep.axes.length > axes.length ? ' (mean ± std over the seeds)' : '';
    plot = errorBarPlot(plotBox, { title: `α_final against ${c.path}${overSeeds}`, x: c.path, y: 'α_final',
      labels: c.curves.map((k) => k.label), xs: c.xs, means: c.curves.map((k) => k.means), errs: c.curves.map((k) => k.errs),
      categories: c.categories, log: useLog });
  }

  function drawTable() {
    const states = new Map(sweep.jobs.map((j) => [j.id, j.state]));
    tableBox.replaceChildren(h('table.points', {},
      h('caption.visually-hidden', {}, 'α_final per point: mean and sample standard deviation over the seeds'),
      h('thead', {}, h('tr', {}, [...axes.map((a) => a.path), 'Finished', 'Succeeded', 'α_final mean', 'std', 'Jobs']
        .map((c) => h('th', { scope: 'col' }, c)))),
      h('tbody', {}, sweep.table.map((r) => h('tr', {},
        axes.map((a) => h('td', {}, show(r.values[a.path]))),
        h('td', {}, `${r.n_finished} of ${r.n_jobs}`), h('td', {}, String(r.n_succeeded)),
        h('td', {}, fmtNumber(r.alpha_final_mean)), h('td', {}, fmtNumber(r.alpha_final_std)),
        h('td.job-links', {}, r.job_ids.map((j) => h('a', { href: `#/jobs/${j}`, title: states.get(j), 'aria-label': `job ${j}, ${states.get(j)}` }, `#${j}`))))))));
  }

  function update(next) {
    if (sweep.state !== 'finished' && next.state === 'finished') announce(`Sweep ${id} finished`);
    sweep = next;
    drawHead();
    drawPlot();
    drawTable();
    follow([sweep]);
  }
  const read = serially(async () => update(await apiJson(base, { signal })));
  const follow = sweepFollower(signal, { moved: drawHead, changed: () => read().catch(() => {}) });
  update(sweep);
}

// One job: its state live from its event stream, the stage 2 series growing as rows arrive,
// the summary and histogram once it has succeeded, the snapshot gallery, downloads, cancel.
import { apiJson, blobUrl, download, streamEvents } from './api.js';
import { announce, busy, cancelButton, isFinal, flatten, fmtDuration, fmtNumber, fmtTime, h, progressBar, reporting, stateBadge, sweepLink } from './dom.js';
import { showFrame } from './frame.js';
import { histogramPlot, linePlot } from './plots.js';
import { frameViewer } from './viewer.js';

const ENERGIES = { ke_trans_J: 'kinetic, translation', ke_rot_J: 'kinetic, rotation', e_zeeman_J: 'Zeeman',
  e_dipolar_J: 'dipolar', e_elastic_J: 'elastic' };
const REFRESH_MS = 1000;  // the series is read again at most this often while running

export async function jobView(main, route, signal) {
  const id = route.id;
  const base = `/api/v1/jobs/${id}`;
  let job = await busy(main, apiJson(base, { signal }));

  const title = h('h1');
  const facts = h('dl.facts');
  const errorBox = h('p.error', { role: 'alert', hidden: true });
  const notice = h('p.error', { role: 'alert' });  // a cancel or download that went wrong
  const act = reporting(notice);
  const cancel = cancelButton('Cancel job', act, () => apiJson(`${base}/cancel`, { method: 'POST' }), update);
  const downloads = {
    series: h('button', { type: 'button', onclick: act(() => download(`${base}/series?format=csv`, `job-${id}-series.csv`)) }, 'Series CSV'),
    summary: h('button', { type: 'button', onclick: act(() => download(`${base}/summary`, `job-${id}-summary.json`)) }, 'Summary JSON'),
    packing: h('button', { type: 'button', onclick: act(() => download(`${base}/packing`, `job-${id}-packing.bin`)) }, 'Packing'),
  };
  const waiting = h('p.muted', {}, 'The plots begin when stage 2 starts (the field switches on at t = 0).');
  const plots = h('div.plots');
  const alphaPlot = linePlot(plots, { title: 'Alignment α(t)', x: 't (µs)', y: 'α = ⟨cos φ⟩', labels: ['α'] });
  const energyPlot = linePlot(plots, { title: 'Energies', x: 't (µs)', y: 'J', labels: Object.values(ENERGIES) });
  const coordPlot = linePlot(plots, { title: 'Coordination', x: 't (µs)', y: 'contacts per body', labels: ['coordination'] });
  const histogram = h('div', {}, h('p.muted', {}, 'The final cos φ histogram comes with the summary.'));
  const summary = h('div.table-wrap', {}, h('p.muted', {}, 'The summary is ready when the job has succeeded.'));
  // #/jobs/7?frame=3 opens the 3D view at frame 3 (#/jobs/7?view=3d: at the latest, in sight).
  const startFrame = route.params?.has('frame') ? route.params.get('frame') : undefined;
  const viewer = frameViewer(base, signal, { start: startFrame === undefined ? undefined : Number(startFrame) });
  const gallery = h('div.gallery', { 'aria-live': 'polite' });
  const galleryNote = h('p.muted', {}, 'Snapshots appear once stage 2 has begun.');

  main.append(
    h('div.view-head', {}, title, h('div.tools', {}, cancel)),
    facts, errorBox, notice,
    h('section', { 'aria-labelledby': 'h-downloads' }, h('h2', { id: 'h-downloads' }, 'Downloads'),
      h('div.actions', {}, Object.values(downloads))),
    h('section', { 'aria-labelledby': 'h-series' }, h('h2', { id: 'h-series' }, 'Stage 2'), waiting, plots),
    h('div.columns', {},
      h('section', { 'aria-labelledby': 'h-hist' }, h('h2', { id: 'h-hist' }, 'cos φ at the end'), histogram),
      h('section', { 'aria-labelledby': 'h-summary' }, h('h2', { id: 'h-summary' }, 'Summary'), summary)),
    h('section', { 'aria-labelledby': 'h-3d', id: 'view-3d' }, h('h2', { id: 'h-3d' }, '3D view and pole figure'), viewer.element),
    h('section', { 'aria-labelledby': 'h-snap' }, h('h2', { id: 'h-snap' }, 'Snapshots'), galleryNote, gallery),
    h('section', { 'aria-labelledby': 'h-spec' }, h('h2', { id: 'h-spec' }, 'Spec'),
      h('details', {}, h('summary', {}, 'The full resolved spec'), h('pre', {}, JSON.stringify(job.spec, null, 2)))));

  // A finished job stays finished: an answer read before its end (a cancel's 202 that
  // arrives after the final event) changes nothing.
  function update(next) {
    if (isFinal(job.state) && !isFinal(next.state)) return;
    const ended = !isFinal(job.state) && isFinal(next.state);
    job = { ...job, ...next };
    title.replaceChildren(`Job #${id} ${job.name || ''} `, stateBadge(job.state));
    const rows = [['State', job.state], ['Stage', job.stage], ['Progress', progressBar(job)], ['α', fmtNumber(job.alpha)],
      ['Created', fmtTime(job.created_at)], ['Started', fmtTime(job.started_at)], ['Finished', fmtTime(job.finished_at)],
      ['Duration', fmtDuration(job.started_at, job.finished_at)], ['Sweep', sweepLink(job)]];
    facts.replaceChildren(...rows.map(([k, v]) => h('div', {}, h('dt', {}, k), h('dd', {}, v))));
    errorBox.hidden = !job.error;
    errorBox.textContent = job.error ? `Failed: ${job.error}` : '';
    cancel.hidden = isFinal(job.state);
    downloads.summary.disabled = job.state !== 'succeeded';
    downloads.packing.disabled = !job.has_packing;
    if (ended) {
      announce(`Job ${id} ${job.state}`);
      finish();
    }
  }

  // --- the series, read in pieces from where the last read ended -----------------------
  const series = { columns: null, rows: [], busy: false, again: false, last: 0 };
  async function readSeries() {
    if (series.busy) {
      series.again = true;
      return;
    }
    series.busy = true;
    try {
      // In pages (docs/api.md): from where the last read ended until there is no next one.
      for (let s = null; !s || s.next_offset != null;) {
        s = await apiJson(`${base}/series?offset=${series.rows.length}`, { signal });
        series.columns = s.columns;
        for (const row of s.rows) series.rows.push(row);
        if (!s.rows.length) break;
      }
      drawSeries();
    } finally {
      series.busy = false;
      series.last = Date.now();
    }
    if (series.again) {
      series.again = false;
      await readSeries();
    }
  }
  function drawSeries() {
    if (!series.rows.length) return;
    waiting.hidden = true;
    const col = (name) => series.rows.map((r) => r[series.columns.indexOf(name)]);
    const t = col('t_s').map((x) => x * 1e6);
    alphaPlot.setData([t, col('alpha')]);
    energyPlot.setData([t, ...Object.keys(ENERGIES).map(col)]);
    coordPlot.setData([t, col('coordination')]);
  }

  // --- snapshots: the list, then one more per snapshot event -------------------------
  const shown = new Set();
  const urls = [];
  signal.addEventListener('abort', () => urls.forEach((u) => URL.revokeObjectURL(u)));
  async function addSnapshot(s) {
    if (shown.has(s.index)) return;
    shown.add(s.index);
    galleryNote.hidden = true;
    const caption = `t = ${Number((s.t_s * 1e6).toPrecision(3))} µs, α = ${fmtNumber(s.alpha)}`;
    const img = h('img', { alt: `the bed at ${caption}`, width: 512, height: 512 });
    gallery.append(h('figure', { 'data-index': s.index },
      h('button.thumb', { type: 'button', title: 'larger, other views', onclick: () => showFrame(base, s, caption) }, img),
      h('figcaption', {}, caption)));
    const url = await blobUrl(s.url, signal);
    urls.push(url);
    img.src = url;
  }
  async function readSnapshots() {
    const { snapshots } = await apiJson(`${base}/snapshots`, { signal });
    viewer.frames(snapshots);
    await Promise.all(snapshots.map(addSnapshot));
  }

  function showSummary(s) {
    const { lo, hi, counts } = s.cos_histogram;
    histogram.replaceChildren();
    histogramPlot(histogram, { title: `cos φ, ${counts.length} bins`, x: 'cos φ', lo, hi, counts });
    summary.replaceChildren(h('table.kv', {}, h('caption.visually-hidden', {}, 'Summary'), h('tbody', {},
      flatten(s).filter(([k]) => !k.startsWith('cos_histogram')).map(([k, v]) =>
        h('tr', {}, h('th', { scope: 'row' }, k), h('td', {}, fmtNumber(v)))))));
  }

  function finish() {
    readSeries().catch(() => {});
    readSnapshots().catch(() => {});
    apiJson(base, { signal }).then((j) => {
      update(j);
      if (j.summary) showSummary(j.summary);
    }).catch(() => {});
  }

  update(job);
  if (startFrame !== undefined || route.params?.get('view') === '3d') document.getElementById('view-3d').scrollIntoView();
  await Promise.allSettled([readSeries(), readSnapshots()]);
  if (job.summary) showSummary(job.summary);
  if (isFinal(job.state)) return;
  // Live: the header from every state and progress event, the series at most once a second.
  let stage = job.stage;
  streamEvents(`${base}/events`, (name, data) => {
    if (name === 'snapshot') {
      viewer.add(data);
      addSnapshot(data).catch(() => {});
      return;
    }
    update({ state: data.state, stage: data.stage, progress: data.progress, alpha: data.alpha, error: data.error ?? job.error });
    if (name === 'progress' && Date.now() - series.last > REFRESH_MS && !series.busy) readSeries().catch(() => {});
    // started_at, has_packing: only in the job itself
    if ((name === 'state' && !isFinal(data.state)) || data.stage !== stage) apiJson(base, { signal }).then(update).catch(() => {});
    stage = data.stage;
  }, signal).catch(() => {});
}

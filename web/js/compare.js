// Compare: pick jobs, overlay their α(t), and their parameters side by side with the rows
// that differ highlighted. The picked ids live in the address (#/compare?ids=1,2).
import { apiJson } from './api.js';
import { flatten, fmtNumber, h, isFinal, stateBadge } from './dom.js';
import { joinSeries, linePlot } from './plots.js';

const RESULTS = ['alpha_final', 't90_s', 'alpha_max', 'packing_fraction_bed', 'coordination_final'];

export async function compareView(main, route, signal) {
  const picked = new Set((route.params.get('ids') || '').split(',').map(Number).filter((n) => n > 0));
  main.append(h('h1', {}, 'Compare jobs'));
  const loading = h('p.muted', {}, 'Loading jobs…');
  main.append(loading);
  const { jobs } = await apiJson('/api/v1/jobs?limit=100', { signal });
  loading.remove();
  if (!jobs.length) {
    main.append(h('p.empty', {}, 'No jobs to compare yet. ', h('a', { href: '#/submit' }, 'Submit one')));
    return;
  }
  const byId = new Map(jobs.map((j) => [j.id, j]));
  const onlyDiff = h('input', { type: 'checkbox', id: 'only-diff', onchange: () => draw() });
  const picker = h('fieldset.picker', {}, h('legend', {}, 'Jobs to compare'),
    jobs.map((j) => h('label.pick', {},
      h('input', { type: 'checkbox', value: j.id, checked: picked.has(j.id), onchange: (e) => {
        if (e.target.checked) picked.add(j.id);
        else picked.delete(j.id);
        history.replaceState(null, '', `#/compare?ids=${[...picked].join(',')}`);
        draw();
      } }), ` #${j.id} ${j.name} `, stateBadge(j.state))));
  const out = h('div', { 'aria-live': 'polite' });
  main.append(h('div.compare', {}, picker,
    h('div', {}, h('div.tools', {}, onlyDiff, h('label', { for: 'only-diff' }, 'Only parameters that differ')), out)));

  const seriesCache = new Map();  // id -> [t (µs), α]
  async function alphaOf(id) {
    if (!seriesCache.has(id)) {
      const s = await apiJson(`/api/v1/jobs/${id}/series`, { signal });
      for (let page = s; page.next_offset != null && page.rows.length;) {  // the rest, page by page
        page = await apiJson(`/api/v1/jobs/${id}/series?offset=${page.next_offset}`, { signal });
        for (const row of page.rows) s.rows.push(row);
      }
      const ti = s.columns.indexOf('t_s');
      const ai = s.columns.indexOf('alpha');
      const final = isFinal(byId.get(id).state);
      const table = [s.rows.map((r) => r[ti] * 1e6), s.rows.map((r) => r[ai])];
      if (!final) return table;  // still growing: read again next time
      seriesCache.set(id, table);
    }
    return seriesCache.get(id);
  }

  let drawing = 0;
  async function draw() {
    const mine = ++drawing;
    const ids = [...picked].filter((id) => byId.has(id)).sort((a, b) => a - b);
    if (ids.length < 2) {
      out.replaceChildren(h('p.empty', {}, 'Pick two or more jobs.'));
      return;
    }
    out.setAttribute('aria-busy', 'true');
    let tables;
    try {
      tables = await Promise.all(ids.map(alphaOf));
    } catch (e) {
      if (!signal.aborted) out.replaceChildren(h('p.error', {}, e.message));
      return;
    }
    if (mine !== drawing) return;
    out.removeAttribute('aria-busy');
    out.replaceChildren();
    const picks = ids.map((id) => byId.get(id));
    linePlot(out, { title: 'α(t)', x: 't (µs)', y: 'α = ⟨cos φ⟩', labels: picks.map((j) => `#${j.id} ${j.name}`), data: joinSeries(tables) });

    const specs = picks.map((j) => new Map(flatten(j.spec).map(([k, v]) => [k, JSON.stringify(v)])));
    const keys = [...new Set(specs.flatMap((m) => [...m.keys()]))];
    const rows = [
      ...RESULTS.map((k) => ({ key: k, result: true, values: picks.map((j) => fmtNumber(j.summary?.[k])) })),
      ...keys.map((k) => ({ key: k, values: specs.map((m) => m.get(k) ?? '–') })),
    ].map((r) => ({ ...r, differs: new Set(r.values).size > 1 }));
    const shownRows = onlyDiff.checked ? rows.filter((r) => r.differs || r.result) : rows;
    out.append(
      h('div.table-wrap', {}, h('table.params', {},
        h('caption', {}, 'Results and parameters; rows that differ are highlighted'),
        h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'key'), picks.map((j) => h('th', { scope: 'col' }, h('a', { href: `#/jobs/${j.id}` }, `#${j.id} ${j.name}`))))),
        h('tbody', {}, shownRows.map((r) => h(`tr${r.differs ? '.differs' : ''}${r.result ? '.result' : ''}`, {},
          h('th', { scope: 'row' }, r.key, r.differs ? h('span.visually-hidden', {}, ' (differs)') : ''),
          r.values.map((v) => h('td', {}, v))))))));
  }
  await draw();
}

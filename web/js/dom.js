// Building elements and formatting values for the views.

// h('a.button', {href: '#/x'}, 'text', child, ...): a tag with optional classes, attributes
// (on* are listeners, hidden/disabled/checked/value are properties) and children.
export function h(tag, attrs = {}, ...children) {
  const [name, ...classes] = tag.split('.');
  const el = document.createElement(name);
  if (classes.length) el.className = classes.join(' ');
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else if (['hidden', 'disabled', 'checked', 'value'].includes(k)) el[k] = v;
    else el.setAttribute(k, v === true ? '' : v);
  }
  el.append(...children.flat().filter((c) => c !== null && c !== undefined && c !== false));
  return el;
}

export function fmtNumber(x) {
  if (x === null || x === undefined) return '–';
  if (typeof x !== 'number' || Number.isInteger(x)) return String(x);
  return String(Number(x.toPrecision(4)));  // 0.9771, 5e-7
}

// Local time as 2024-05-01 09:30:12: short, and sorts as it reads.
export function fmtTime(iso) {
  if (!iso) return '–';
  const d = new Date(iso);
  const p = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())} ${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}`;
}

export function fmtDuration(startIso, endIso) {
  if (!startIso) return '–';
  const s = Math.max(0, ((endIso ? new Date(endIso) : new Date()) - new Date(startIso)) / 1000);
  if (s < 60) return `${s.toFixed(1)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${Math.round((s % 3600) / 60)} min`;
}

// succeeded, failed and cancelled are final (docs/api.md, job states).
export const isFinal = (state) => ['succeeded', 'failed', 'cancelled'].includes(state);

export const stateBadge = (state) => h(`span.badge.state-${state}`, {}, state);

export function progressBar(item, what = 'job') {
  const pct = Math.round((item.progress || 0) * 100);
  return h('progress', { max: 100, value: pct, 'aria-label': `progress of ${what} ${item.id}`, title: `${pct} %` });
}

// The sweep a job belongs to, as a link ('–' for a job of its own).
export const sweepLink = (job) => (job.sweep_id ? h('a', { href: `#/sweeps/${job.sweep_id}` }, `sweep #${job.sweep_id}`) : '–');

// act(f): a click handler running f, whose error (a cancel or download that went wrong) is
// shown in notice.
export const reporting = (notice) => (f) => () => {
  notice.textContent = '';
  return f().catch((e) => { notice.textContent = e.message; });
};

// A red button running post() through act, disabled meanwhile; its answer goes to then().
// An answer with cancel_requested (202: running jobs were asked to stop) leaves it
// disabled as "Cancelling…": the view hides it once the end has come.
export function cancelButton(label, act, post, then) {
  const button = h('button.danger', { type: 'button', onclick: act(async () => {
    button.disabled = true;
    let requested = false;
    try {
      const answer = await post();
      requested = answer.cancel_requested === true;
      if (requested) button.textContent = 'Cancelling…';
      await then(answer);
    } finally {
      button.disabled = requested;
    }
  }) }, label);
  return button;
}

// The answer of promise, with el marked busy until it comes.
export async function busy(el, promise) {
  el.setAttribute('aria-busy', 'true');
  try {
    return await promise;
  } finally {
    el.removeAttribute('aria-busy');
  }
}

// Says text to screen readers through the page's polite live region.
export function announce(text) {
  document.getElementById('status').textContent = text;
}

// Nested objects as [dotted.key, value] pairs (arrays stay values).
export function flatten(obj, prefix = '') {
  return Object.entries(obj).flatMap(([k, v]) =>
    v && typeof v === 'object' && !Array.isArray(v) ? flatten(v, `${prefix}${k}.`) : [[prefix + k, v]]);
}

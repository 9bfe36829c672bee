// Submit: a preset's full spec, edited in a form of its key parameters or as JSON, sent as a
// spec; the server's validation errors are shown at the fields their JSON pointers name.
import { apiJson, postJson } from './api.js';
import { announce, h } from './dom.js';

// [dotted spec key, label, unit, input type]
const FIELDS = [
  ['name', 'Name', '', 'text'],
  ['alignment.field_T', 'Field B', 'T', 'number'],
  ['material.friction', 'Friction μ', '', 'number'],
  ['packing.filling_density_g_cm3', 'Filling density ρf', 'g/cm³', 'number'],
  ['particles.count', 'Particles N', '', 'number'],
  ['seed', 'Seed', '', 'number'],
  ['alignment.duration_us', 'Stage 2 duration', 'µs', 'number'],
];

const pointer = (key) => `/${key.split('.').join('/')}`;
const inputId = (key) => `f-${key.replace(/\./g, '-')}`;

function getKey(obj, key) {
  return key.split('.').reduce((o, k) => (o == null ? undefined : o[k]), obj);
}
function setKey(obj, key, value) {
  const parts = key.split('.');
  const last = parts.pop();
  parts.reduce((o, k) => (o[k] ??= {}), obj)[last] = value;
}

export async function submitView(main, route, signal) {
  main.append(h('h1', {}, 'Submit a job'));
  const loading = h('p.muted', {}, 'Loading presets…');
  main.append(loading);
  const { presets } = await apiJson('/api/v1/presets', { signal });
  loading.remove();

  let spec = structuredClone(presets[0].spec);
  let mode = 'form';
  const presetSelect = h('select', { id: 'preset' }, presets.map((p) => h('option', { value: p.name }, p.name)));
  const presetHelp = h('p.muted', { id: 'preset-help' });
  presetSelect.setAttribute('aria-describedby', 'preset-help');
  const inputs = {};
  const errors = {};
  const fieldBoxes = [['priority', 'Priority', 'higher runs first', 'number'], ...FIELDS].map(([key, label, unit, type]) => {
    const id = inputId(key);
    inputs[key] = h('input', { id, name: key, type, step: type === 'number' ? 'any' : null, 'aria-describedby': `${id}-error` });
    errors[key] = h('p.field-error', { id: `${id}-error` });
    return h('div.field', {}, h('label', { for: id }, label, unit ? h('span.unit', {}, ` (${unit})`) : ''), inputs[key], errors[key]);
  });
  inputs.priority.value = 0;
  const json = h('textarea', { id: 'spec-json', rows: 24, spellcheck: 'false', 'aria-describedby': 'spec-json-error' });
  const jsonError = h('p.field-error', { id: 'spec-json-error' });
  const formPart = h('div.grid', {}, fieldBoxes.slice(1));
  const jsonPart = h('div.field', { hidden: true }, h('label', { for: 'spec-json' }, 'Full spec (docs/spec.md)'), json, jsonError);
  const general = h('div.error', { role: 'alert' });
  const submit = h('button', { type: 'submit' }, 'Submit');
  const modeButtons = ['form', 'json'].map((m) => h('button.tab', { type: 'button', 'aria-pressed': String(m === mode), onclick: () => setMode(m) },
    m === 'form' ? 'Key parameters' : 'Full JSON'));

  function fillForm() {
    for (const [key] of FIELDS) inputs[key].value = getKey(spec, key) ?? '';
  }
  function readForm() {
    for (const [key, , , type] of FIELDS) {
      const v = inputs[key].value.trim();
      setKey(spec, key, type === 'number' ? (v === '' ? null : Number(v)) : v);
    }
  }
  function setMode(m) {
    if (m === mode) return;
    if (m === 'json') {
      readForm();
      json.value = JSON.stringify(spec, null, 2);
    } else {
      try {
        spec = JSON.parse(json.value);
      } catch (e) {
        jsonError.textContent = `Not valid JSON: ${e.message}`;
        return;
      }
      fillForm();
    }
    mode = m;
    clearErrors();
    formPart.hidden = m !== 'form';
    jsonPart.hidden = m !== 'json';
    modeButtons.forEach((b, i) => b.setAttribute('aria-pressed', String(['form', 'json'][i] === m)));
  }
  function clearErrors() {
    general.replaceChildren();
    jsonError.textContent = '';
    for (const key of Object.keys(inputs)) {
      errors[key].textContent = '';
      inputs[key].removeAttribute('aria-invalid');
    }
    json.removeAttribute('aria-invalid');
  }
  // Each detail at the field its path names, the rest in a list under the summary; in JSON
  // mode all of them under the editor.
  function showErrors(err) {
    const unplaced = [];
    for (const d of err.details) {
      const key = mode === 'form' ? Object.keys(inputs).find((k) => d.path === pointer(k)) : null;
      if (key) {
        errors[key].textContent = d.message;
        inputs[key].setAttribute('aria-invalid', 'true');
      } else unplaced.push(d);
    }
    let first = Object.values(inputs).find((i) => i.hasAttribute('aria-invalid'));  // in the form's order
    general.append(h('p', {}, h('strong', {}, 'Not submitted: '), err.message));
    if (unplaced.length) {
      const list = h('ul', {}, unplaced.map((d) => h('li', {}, h('code', {}, d.path || '(body)'), ' ', d.message)));
      if (mode === 'json') {
        jsonError.replaceChildren(list);
        json.setAttribute('aria-invalid', 'true');
        first ??= json;
      } else general.append(list);
    }
    (first || general).focus();
  }

  presetSelect.addEventListener('change', () => {
    const p = presets.find((x) => x.name === presetSelect.value);
    spec = structuredClone(p.spec);
    presetHelp.textContent = p.description;
    fillForm();
    json.value = JSON.stringify(spec, null, 2);
    clearErrors();
  });
  presetHelp.textContent = presets[0].description;
  fillForm();

  const form = h('form.card', {
    novalidate: true,
    onsubmit: async (e) => {
      e.preventDefault();
      clearErrors();
      if (mode === 'form') readForm();
      else {
        try {
          spec = JSON.parse(json.value);
        } catch (x) {
          jsonError.textContent = `Not valid JSON: ${x.message}`;
          json.setAttribute('aria-invalid', 'true');
          json.focus();
          return;
        }
      }
      const p = inputs.priority.value.trim();
      submit.disabled = true;
      try {
        const job = await postJson('/api/v1/jobs', { ...spec, priority: p === '' ? 0 : Number(p) });
        announce(`Job ${job.id} submitted`);
        location.hash = `#/jobs/${job.id}`;
      } catch (x) {
        if (x.status >= 400) showErrors(x);
      } finally {
        submit.disabled = false;
      }
    },
  },
  h('div.grid', {}, h('div.field', {}, h('label', { for: 'preset' }, 'Preset'), presetSelect, presetHelp), fieldBoxes[0]),
  h('div.tabs', { role: 'group', 'aria-label': 'Edit as' }, modeButtons),
  formPart, jsonPart, general, h('div.actions', {}, submit));
  general.tabIndex = -1;
  main.append(form);
}

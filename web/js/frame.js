// A snapshot's frame drawn again on demand (GET /jobs/{id}/render.png), larger, in a dialog
// where the view and a slab through the bed can be chosen.
import { blobUrl } from './api.js';
import { h } from './dom.js';

const SIZE = 800;

export function showFrame(base, snapshot, caption) {
  const view = h('select', { id: 'frame-view' }, ['iso', 'front', 'top'].map((v) => h('option', { value: v }, v)));
  const slab = h('input', { id: 'frame-slab', type: 'number', step: 'any', value: 0, 'aria-describedby': 'frame-error' });
  const error = h('p.field-error', { id: 'frame-error', role: 'alert' });
  const img = h('img', { alt: `the bed at ${caption}`, width: SIZE, height: SIZE });
  let url = null;
  async function draw() {
    error.textContent = '';
    const query = new URLSearchParams({ t: snapshot.t_s, view: view.value, slab: slab.value || 0, width: SIZE, height: SIZE });
    try {
      const next = await blobUrl(`${base}/render.png?${query}`);
      if (url) URL.revokeObjectURL(url);
      img.src = url = next;
    } catch (e) {
      error.textContent = e.message;
    }
  }
  const dialog = h('dialog.frame', { 'aria-label': `the bed at ${caption}`, onclose: () => {
    if (url) URL.revokeObjectURL(url);
    dialog.remove();
  } },
  h('div.tools', {}, h('strong', {}, caption),
    h('label', { for: 'frame-view' }, 'View'), view,
    h('label', { for: 'frame-slab' }, 'Slab (d, 0: all)'), slab,
    h('button', { type: 'button', onclick: () => dialog.close() }, 'Close')),
  error, img);
  view.addEventListener('change', draw);
  slab.addEventListener('change', draw);
  document.body.append(dialog);
  dialog.showModal();
  draw();
}

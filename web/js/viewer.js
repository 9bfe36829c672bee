// The 3D view of a job's stored frames (WebGL, three.js from web/vendor/): spheres drawn
// as shaded point sprites (impostors: two triangles a sphere, whatever the count, where a
// tessellated sphere costs a hundred) coloured by cos φ with the PNGs' viridis table (sent
// with every frame),
// optional moment arrows, the container and the field arrow; orbit, zoom and pan with the
// mouse or touch, preset views, a clip plane, a time slider with play, following a running
// job, picking; the pole figure of the frame beside it.
import * as THREE from '../vendor/three.module.js';
import { OrbitControls } from '../vendor/OrbitControls.js';
import { api, blobUrl } from './api.js';
import { fmtNumber, h } from './dom.js';

const HEADER = 88;
const TABLE = 256 * 4;
const PLAY_MS = 600;     // one frame per this while playing
const KEPT_FRAMES = 12;  // parsed frames kept for the slider (the browser keeps the bytes too)

// GET /jobs/{id}/frames/{n} (docs/rendering.md, "The viewer's frame").
export function parseFrame(buffer) {
  const v = new DataView(buffer);
  const magic = new TextDecoder().decode(new Uint8Array(buffer, 0, 8));
  if (magic !== 'MAGVIEW1') throw new Error('not a frame of this viewer\'s version');
  const n = v.getUint32(8, true);
  const f64 = (k) => v.getFloat64(16 + 8 * k, true);
  const at = HEADER + TABLE;
  if (buffer.byteLength !== at + 36 * n) throw new Error('the frame is cut short');
  return {
    n, stage: v.getUint32(12, true), step: f64(0), t_s: f64(1), alpha: f64(2), side: f64(3), lid: f64(4),
    field: new THREE.Vector3(f64(5), f64(6), f64(7)), unit_m: f64(8),
    table: new Uint8Array(buffer, HEADER, TABLE),
    centre: new Float32Array(buffer, at, 3 * n),
    moment: new Float32Array(buffer, at + 12 * n, 3 * n),
    radius: new Float32Array(buffer, at + 24 * n, n),
    cos: new Float32Array(buffer, at + 28 * n, n),
    body: new Int32Array(buffer, at + 32 * n, n),
  };
}

// The table entry of cos φ, as the PNGs pick it: the nearest of 256 over [-1, 1].
const tableIndex = (c) => Math.min(255, Math.max(0, Math.round((Math.min(1, Math.max(-1, c)) + 1) / 2 * 255)));

// A sphere as a point sprite: the disc of its projected size, shaded as the sphere's front
// half lit from the viewer's side; clipped (with the clip plane) by its centre, as the
// PNGs' slab keeps or drops whole spheres. Colours stay sRGB, as in the table.
const SPHERE_VERTEX = `
  attribute float radius;
  attribute vec3 colour;
  uniform float pixelsPerUnit;  // at distance 1 from the camera
  varying vec3 vColour;
  #include <clipping_planes_pars_vertex>
  void main() {
    vec4 mvPosition = modelViewMatrix * vec4(position, 1.0);
    #include <clipping_planes_vertex>
    gl_Position = projectionMatrix * mvPosition;
    gl_PointSize = 2.0 * radius * pixelsPerUnit / -mvPosition.z;
    vColour = colour;
  }`;
const SPHERE_FRAGMENT = `
  varying vec3 vColour;
  #include <clipping_planes_pars_fragment>
  void main() {
    #include <clipping_planes_fragment>
    vec2 p = vec2(2.0 * gl_PointCoord.x - 1.0, 1.0 - 2.0 * gl_PointCoord.y);
    float r2 = dot(p, p);
    if (r2 > 1.0) discard;
    vec3 n = vec3(p, sqrt(1.0 - r2));
    float diffuse = max(dot(n, normalize(vec3(0.3, 0.5, 1.0))), 0.0);
    gl_FragColor = vec4(vColour * (0.5 + 0.6 * diffuse), 1.0);
  }`;

const VIEWS = {
  iso: { dir: [0.95, -1.5, 1.0], up: [0, 0, 1] },
  front: { dir: [0, -1, 0], up: [0, 0, 1] },
  top: { dir: [0, 0, 1], up: [0, 1, 0] },
};

// The viewer of the job at base ('/api/v1/jobs/7'): its element, frames(list) with the
// snapshot list, add(snapshot) for one more (followed when the last is on screen), show(n).
export function frameViewer(base, signal, { start } = {}) {
  const canvas = h('canvas.viewer-canvas', { 'aria-label': '3D view of the bed: drag to turn, wheel to zoom, right-drag to pan', role: 'img', tabindex: 0 });
  const error = h('p.error.viewer-error', { role: 'alert' });
  const label = h('p.viewer-label', { 'aria-live': 'polite' }, 'The 3D view begins with stage 2.');
  const pick = h('p.viewer-pick.muted', {}, 'Click a sphere for its id and cos φ.');
  const slider = h('input', { type: 'range', id: 'viewer-time', min: 0, max: 0, step: 1, value: 0, disabled: true });
  const number = h('input', { type: 'number', id: 'viewer-frame', min: 0, step: 1, value: 0 });
  const play = h('button', { type: 'button', 'aria-pressed': 'false', disabled: true }, 'Play');
  const spin = h('button', { type: 'button', 'aria-pressed': 'false' }, 'Spin');
  const arrows = h('input', { type: 'checkbox', id: 'viewer-arrows' });
  const clipAxis = h('select', { id: 'viewer-clip' }, [['', 'none'], ['x', 'x'], ['y', 'y'], ['z', 'z']].map(([v, t]) => h('option', { value: v }, t)));
  const clipAt = h('input', { type: 'range', id: 'viewer-clip-at', min: 0, max: 1, step: 0.01, value: 0.5, disabled: true });
  const bar = h('canvas.viewer-bar', { width: 16, height: 256, 'aria-hidden': 'true' });
  const pole = h('img.viewer-pole', { alt: 'pole figure of the frame on screen', width: 1200, height: 600 });
  const poleError = h('p.error', { role: 'alert' });
  const viewButtons = Object.keys(VIEWS).map((name) => h('button.tab', { type: 'button', onclick: () => setView(name) }, name));

  const element = h('div.viewer', {},
    h('div.tools', {}, h('span.muted', {}, 'View'), viewButtons, spin,
      h('label', { for: 'viewer-arrows' }, arrows, ' moment arrows'),
      h('label', { for: 'viewer-clip' }, 'Clip'), clipAxis, h('label.visually-hidden', { for: 'viewer-clip-at' }, 'Clip position'), clipAt),
    h('div.viewer-row', {},
      h('div.viewer-stage', {}, canvas, error),
      h('div.viewer-legend', {}, h('span', {}, 'cos φ'), h('span', {}, '+1'), bar, h('span', {}, '−1'))),
    h('div.tools', {}, play, h('label', { for: 'viewer-time' }, 'Frame'), slider,
      h('label.visually-hidden', { for: 'viewer-frame' }, 'Frame number'), number, label),
    pick,
    h('figure.viewer-pole-figure', {}, pole, poleError));

  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  } catch (e) {
    error.textContent = `The 3D view needs WebGL, which this browser does not offer (${e.message}).`;
    return { element, frames() {}, add() {}, show() {} };
  }
  renderer.localClippingEnabled = true;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xffffff);
  const camera = new THREE.PerspectiveCamera(30, 1, 0.1, 1000);
  camera.up.set(0, 0, 1);
  scene.add(camera, new THREE.AmbientLight(0xffffff, 1.4));
  const light = new THREE.DirectionalLight(0xffffff, 1.8);
  light.position.set(0.3, 0.5, 1);
  camera.add(light);  // lit from the viewer's side whichever way the bed is turned
  const controls = new OrbitControls(camera, canvas);
  controls.enableDamping = false;
  controls.autoRotateSpeed = 4;
  const clip = new THREE.Plane(new THREE.Vector3(-1, 0, 0), 0);
  const sphereMaterial = new THREE.ShaderMaterial({ vertexShader: SPHERE_VERTEX, fragmentShader: SPHERE_FRAGMENT,
    uniforms: { pixelsPerUnit: { value: 500 } }, clipping: true });
  const arrowMaterial = new THREE.MeshLambertMaterial();
  let spheres = null;
  let arrowMesh = null;
  let decor = null;
  let frame = null;
  let list = [];
  let index = -1;
  let wanted = -1;
  let following = start === undefined;  // the latest frame on screen: new ones are shown
  let fitted = false;
  let view = 'iso';
  const kept = new Map();  // index -> parsed frame, the last KEPT_FRAMES

  const draw = () => renderer.render(scene, camera);
  controls.addEventListener('change', draw);
  function resize() {
    const w = canvas.clientWidth || 800;
    const hgt = canvas.clientHeight || 560;
    renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    renderer.setSize(w, hgt, false);
    sphereMaterial.uniforms.pixelsPerUnit.value = renderer.getDrawingBufferSize(new THREE.Vector2()).y /
      (2 * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)));
    camera.aspect = w / hgt;
    camera.updateProjectionMatrix();
    draw();
  }
  const observer = new ResizeObserver(resize);
  observer.observe(canvas);
  signal?.addEventListener('abort', () => {
    observer.disconnect();
    clearInterval(playing);
    renderer.setAnimationLoop(null);
    controls.dispose();
    renderer.dispose();
  });

  // --- the scene of a frame -------------------------------------------------------------
  function drawBar(table) {
    const g = bar.getContext('2d');
    for (let y = 0; y < 256; y++) {
      const k = 255 - y;
      g.fillStyle = `rgb(${table[4 * k]} ${table[4 * k + 1]} ${table[4 * k + 2]})`;
      g.fillRect(0, y, bar.width, 1);
    }
  }

  function buildDecor(f) {
    if (decor) scene.remove(decor);
    decor = new THREE.Group();
    const box = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(f.side, f.side, f.lid)),
      new THREE.LineBasicMaterial({ color: 0x4d4d4d }));
    box.position.set(f.side / 2, f.side / 2, f.lid / 2);
    const len = 0.45 * Math.max(f.side, f.lid);
    const field = f.field.clone().normalize();
    const tail = new THREE.Vector3(-0.25 * f.side - 1, f.side / 2, f.lid / 2).addScaledVector(field, -len / 2);
    const arrow = new THREE.ArrowHelper(field, tail, len, 0xd62728, 0.25 * len, 0.12 * len);
    decor.add(box, arrow);
    scene.add(decor);
  }

  function buildSpheres(f) {
    const n = f.n;
    if (spheres) {
      scene.remove(spheres);
      spheres.geometry.dispose();
    }
    const geometry = new THREE.BufferGeometry();
    const scale = arrows.checked ? 0.4 : 1;
    const radius = new Float32Array(n);
    const colour = new Float32Array(3 * n);
    for (let i = 0; i < n; i++) {
      radius[i] = f.radius[i] * scale;
      const k = tableIndex(f.cos[i]) * 4;
      colour.set([f.table[k] / 255, f.table[k + 1] / 255, f.table[k + 2] / 255], 3 * i);
    }
    geometry.setAttribute('position', new THREE.BufferAttribute(f.centre, 3));
    geometry.setAttribute('radius', new THREE.BufferAttribute(radius, 1));
    geometry.setAttribute('colour', new THREE.BufferAttribute(colour, 3));
    spheres = new THREE.Points(geometry, sphereMaterial);
    spheres.frustumCulled = false;
    scene.add(spheres);
    buildArrows(f);
  }

  function buildArrows(f) {
    if (arrowMesh) {
      scene.remove(arrowMesh);
      arrowMesh.geometry.dispose();
      arrowMesh = null;
    }
    if (!arrows.checked) return;
    const geometry = new THREE.ConeGeometry(0.22, 1.7, 8).translate(0, 0.85 - 0.75, 0);  // base 0.75 r behind the centre
    arrowMesh = new THREE.InstancedMesh(geometry, arrowMaterial, f.n);
    const m = new THREE.Matrix4();
    const q = new THREE.Quaternion();
    const yAxis = new THREE.Vector3(0, 1, 0);
    const d = new THREE.Vector3();
    const c = new THREE.Color();
    for (let i = 0; i < f.n; i++) {
      const r = f.radius[i];
      d.set(f.moment[3 * i], f.moment[3 * i + 1], f.moment[3 * i + 2]).normalize();
      q.setFromUnitVectors(yAxis, d);
      m.compose(new THREE.Vector3(f.centre[3 * i], f.centre[3 * i + 1], f.centre[3 * i + 2]), q, new THREE.Vector3(r, r, r));
      arrowMesh.setMatrixAt(i, m);
      const k = tableIndex(f.cos[i]) * 4;
      arrowMesh.setColorAt(i, c.setRGB(f.table[k] / 255, f.table[k + 1] / 255, f.table[k + 2] / 255, THREE.SRGBColorSpace));
    }
    scene.add(arrowMesh);
  }

  function setView(name) {
    view = name;
    viewButtons.forEach((b) => b.setAttribute('aria-pressed', String(b.textContent === name)));
    if (!frame) return;
    const centre = new THREE.Vector3(frame.side / 2, frame.side / 2, frame.lid / 2);
    const radius = 0.5 * Math.hypot(frame.side * 1.3, frame.side, frame.lid);  // the box and the field arrow
    const dist = radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2)) / Math.min(1, camera.aspect) * 0.9;
    const { dir, up } = VIEWS[name];
    camera.up.set(...up);
    camera.position.copy(centre).addScaledVector(new THREE.Vector3(...dir).normalize(), dist);
    camera.near = dist / 100;
    camera.far = dist * 10;
    camera.updateProjectionMatrix();
    controls.target.copy(centre);
    controls.update();
    draw();
  }

  function setClip() {
    const axis = clipAxis.value;
    clipAt.disabled = !axis;
    const planes = axis && frame ? [clip] : [];
    if (axis && frame) {
      const k = { x: 0, y: 1, z: 2 }[axis];
      const extent = k === 2 ? frame.lid : frame.side;
      clip.normal.set(k === 0 ? -1 : 0, k === 1 ? -1 : 0, k === 2 ? -1 : 0);
      clip.constant = Number(clipAt.value) * extent;  // keeps what lies below the position
    }
    sphereMaterial.clippingPlanes = planes;
    arrowMaterial.clippingPlanes = planes;
    sphereMaterial.needsUpdate = arrowMaterial.needsUpdate = true;
    draw();
  }

  function showParsed(f, n) {
    frame = f;
    index = n;
    error.textContent = '';
    drawBar(f.table);
    buildDecor(f);
    buildSpheres(f);
    if (!fitted) {
      fitted = true;
      setView(view);
    }
    setClip();
    label.textContent = `t = ${Number((f.t_s * 1e6).toPrecision(3))} µs, α = ${fmtNumber(f.alpha)}, ${f.n} spheres`;
    slider.value = n;
    number.value = n;
    pick.textContent = 'Click a sphere for its id and cos φ.';
    draw();
    showPole(n);
  }

  // --- frames: fetched (the browser revalidates its copy by ETag), parsed, kept --------
  async function show(n) {
    wanted = n;
    try {
      let f = kept.get(n);
      if (!f) {
        const res = await api(`${base}/frames/${n}`, { signal });
        f = parseFrame(await res.arrayBuffer());
        kept.set(n, f);
        if (kept.size > KEPT_FRAMES) kept.delete(kept.keys().next().value);
      }
      if (wanted === n) showParsed(f, n);
    } catch (e) {
      if (signal?.aborted) return;
      if (wanted !== n) return;
      error.textContent = `Frame ${n}: ${e.message}`;
      number.value = n;
    }
  }

  let poleUrl = null;
  async function showPole(n) {
    try {
      const url = await blobUrl(`${base}/snapshots/${n}/pole-figure.png`, signal);
      if (index !== n) return URL.revokeObjectURL(url);
      if (poleUrl) URL.revokeObjectURL(poleUrl);
      pole.src = poleUrl = url;
      poleError.textContent = '';
    } catch (e) {
      if (!signal?.aborted) poleError.textContent = `Pole figure of frame ${n}: ${e.message}`;
    }
  }
  signal?.addEventListener('abort', () => poleUrl && URL.revokeObjectURL(poleUrl));

  // --- time: slider, number, play, follow ----------------------------------------------
  function setList(snapshots) {
    list = snapshots;
    slider.max = Math.max(0, list.length - 1);
    number.max = Math.max(0, list.length - 1);
    slider.disabled = list.length < 2;
    play.disabled = list.length < 2;
  }
  slider.addEventListener('input', () => {
    following = Number(slider.value) === list.length - 1;
    show(Number(slider.value));
  });
  number.addEventListener('change', () => {
    const n = Number(number.value);
    following = n === list.length - 1;
    show(Number.isInteger(n) ? n : number.value);
  });
  let playing = null;
  function stopPlaying() {
    clearInterval(playing);
    playing = null;
    play.textContent = 'Play';
    play.setAttribute('aria-pressed', 'false');
  }
  play.addEventListener('click', () => {
    if (playing) return stopPlaying();
    play.textContent = 'Pause';
    play.setAttribute('aria-pressed', 'true');
    if (index >= list.length - 1) show(0);
    playing = setInterval(() => {
      if (index >= list.length - 1) return stopPlaying();
      show(index + 1);
    }, PLAY_MS);
  });
  spin.addEventListener('click', () => {
    controls.autoRotate = !controls.autoRotate;
    spin.setAttribute('aria-pressed', String(controls.autoRotate));
    renderer.setAnimationLoop(controls.autoRotate ? () => controls.update() : null);
  });
  arrows.addEventListener('change', () => frame && (buildSpheres(frame), draw()));
  clipAxis.addEventListener('change', setClip);
  clipAt.addEventListener('input', setClip);

  // --- picking: a click (not a drag) on a sphere ---------------------------------------
  let down = null;
  canvas.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
  canvas.addEventListener('pointerup', (e) => {
    if (!down || !spheres || !frame || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4) return;
    // The nearest sphere whose projected disc holds the point (and not clipped away).
    const rect = canvas.getBoundingClientRect();
    const x = (e.clientX - rect.left) / rect.width * 2 - 1, y = -((e.clientY - rect.top) / rect.height) * 2 + 1;
    const tanHalf = Math.tan(THREE.MathUtils.degToRad(camera.fov / 2));
    const view = camera.matrixWorldInverse;
    const p = new THREE.Vector3();
    const clipping = sphereMaterial.clippingPlanes?.length > 0;
    let best = -1, bestDepth = Infinity;
    for (let i = 0; i < frame.n; i++) {
      p.set(frame.centre[3 * i], frame.centre[3 * i + 1], frame.centre[3 * i + 2]);
      if (clipping && clip.distanceToPoint(p) < 0) continue;
      p.applyMatrix4(view);
      const depth = -p.z;
      if (depth <= 0 || depth >= bestDepth) continue;
      const sx = p.x / (depth * tanHalf * camera.aspect), sy = p.y / (depth * tanHalf);
      const r = spheres.geometry.attributes.radius.array[i] / (depth * tanHalf);
      if ((sx - x) ** 2 * camera.aspect ** 2 + (sy - y) ** 2 <= r * r) {
        best = i;
        bestDepth = depth;
      }
    }
    if (best < 0) {
      pick.textContent = 'No sphere there.';
      return;
    }
    const i = best;
    const d = frame.unit_m * 1e6;
    pick.textContent = `Sphere ${i + 1} of body ${frame.body[i] + 1}: cos φ = ${fmtNumber(frame.cos[i])}, at (` +
      `${[0, 1, 2].map((k) => fmtNumber(frame.centre[3 * i + k] * d)).join(', ')}) µm. Speeds and contacts are not stored in frames.`;
  });

  setView(view);
  return {
    element,
    // The job's snapshot list (read again when the job ends: the last frames' events can
    // come after its final state): the slider spans it; the first shown is start (a number
    // from the address), or the latest; later, the latest when it was on screen.
    frames(snapshots) {
      const grew = snapshots.length > list.length;
      setList(snapshots);
      if (index < 0 && wanted < 0 && (snapshots.length || start !== undefined)) show(start ?? snapshots.length - 1);
      else if (grew && following && !playing) show(list.length - 1);
    },
    // One more snapshot of a running job: shown when the latest was on screen.
    add(snapshot) {
      if (list.some((s) => s.index === snapshot.index)) return;
      setList([...list, snapshot].sort((a, b) => a.index - b.index));
      if (following && !playing) show(list.length - 1);
    },
    show,
  };
}

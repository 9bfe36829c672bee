// uPlot charts that follow the width of their container.
import uPlot from '../vendor/uPlot.esm.js';
import { h } from './dom.js';

const palette = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2'];

const HEIGHT = 240;
// 2e-13, 0.25; a log axis leaves some ticks unlabelled (null)
const ticks = (u, values) => values.map((v) => (v === null ? '' : String(Number(v.toPrecision(3)))));

function mount(container, title, opts, data) {
  const box = h('figure.plot', { 'aria-label': title });
  container.append(box);
  const width = () => Math.max(240, box.clientWidth || container.clientWidth || 600);
  const plot = new uPlot({ title, width: width(), height: HEIGHT, ...opts }, data, box);
  const resize = new ResizeObserver(() => (box.isConnected ? plot.setSize({ width: width(), height: HEIGHT }) : resize.disconnect()));
  resize.observe(box);
  return plot;
}

// Lines over a shared x: data is [xs, ys1, ys2, ...].
export function linePlot(container, { title, x, y, labels, data }) {
  return mount(container, title, {
    scales: { x: { time: false } },
    axes: [{ label: x }, { label: y, size: 80, values: ticks }],
    series: [{ label: x }, ...labels.map((label, i) => ({ label, stroke: palette[i % palette.length], width: 1.5, spanGaps: true }))],
  }, data || [[], ...labels.map(() => [])]);
}

// Bars of a histogram with equal bins over [lo, hi].
export function histogramPlot(container, { title, x, lo, hi, counts }) {
  const w = (hi - lo) / counts.length;
  const centres = counts.map((_, i) => lo + (i + 0.5) * w);
  return mount(container, title, {
    scales: { x: { time: false, range: [lo, hi] } },
    axes: [{ label: x }, { label: 'bodies', size: 60 }],
    series: [{ label: x }, { label: 'bodies', fill: '#1f77b480', stroke: palette[0], points: { show: false }, paths: uPlot.paths.bars({ size: [1, Infinity] }) }],
    legend: { show: false },
  }, [centres, counts]);
}

// Points (joined by lines on a numeric x) with ± error whiskers drawn after the series:
// means and errs hold one array per curve over xs, null where a curve has no point or no
// error (at least one point). With categories, x is 0, 1, … and named by them; log: a log
// x scale.
export function errorBarPlot(container, { title, x, y, labels, xs, means, errs, categories, log }) {
  const whiskers = (u) => {
    const { ctx } = u;
    const cap = 4 * devicePixelRatio;
    ctx.save();
    ctx.beginPath();
    ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
    ctx.clip();
    ctx.lineWidth = 1.5 * devicePixelRatio;
    errs.forEach((err, k) => {
      if (!u.series[k + 1].show) return;
      ctx.strokeStyle = palette[k % palette.length];
      ctx.beginPath();
      xs.forEach((xv, i) => {
        const [m, e] = [means[k][i], err[i]];
        if (m === null || e === null) return;
        const px = u.valToPos(xv, 'x', true);
        for (const py of [u.valToPos(m + e, 'y', true), u.valToPos(m - e, 'y', true)]) {
          ctx.moveTo(px, u.valToPos(m, 'y', true));
          ctx.lineTo(px, py);
          ctx.moveTo(px - cap, py);
          ctx.lineTo(px + cap, py);
        }
      });
      ctx.stroke();
    });
    ctx.restore();
  };
  // The y range holds the whiskers (uPlot's own range sees only the means).
  const ends = means.flatMap((ms, k) => ms.flatMap((m, i) => (m === null ? [] : [m - (errs[k][i] ?? 0), m + (errs[k][i] ?? 0)])));
  const [lo, hi] = [Math.min(...ends), Math.max(...ends)];
  const pad = Math.max(hi - lo, 0.02) * 0.1;
  const xAxis = categories
    ? { label: x, splits: () => categories.map((_, i) => i), values: (u, splits) => splits.map((i) => categories[i] ?? '') }
    : { label: x, values: ticks };
  return mount(container, title, {
    scales: {
      // Room beside the outer points for their markers and whiskers.
      x: categories ? { time: false, range: [-0.5, categories.length - 0.5] }
        : { time: false, distr: log ? 3 : 1, range: (u, a, b) => (log ? [a / 1.25, b * 1.25] : [a - (b - a || 1) * 0.05, b + (b - a || 1) * 0.05]) },
      y: { range: [lo - pad, hi + pad] },
    },
    axes: [xAxis, { label: y, size: 80, values: ticks }],
    series: [{ label: x, ...(categories && { value: (u, i) => categories[i] ?? '' }) },
      ...labels.map((label, i) => ({ label, stroke: palette[i % palette.length], width: 1.5, spanGaps: true,
        points: { show: true, size: 8, fill: palette[i % palette.length] }, ...(categories && { paths: () => null }) }))],
    hooks: { draw: [whiskers] },
  }, [xs, ...means]);
}

// Series with their own xs on one x axis (missing points are null).
export const joinSeries = (tables) => uPlot.join(tables);

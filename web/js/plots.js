// uPlot charts that follow the width of their container.
import uPlot from '../vendor/uPlot.esm.js';
import { h } from './dom.js';

const palette = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2'];

const HEIGHT = 240;
const ticks = (u, values) => values.map((v) => String(Number(v.toPrecision(3))));  // 2e-13, 0.25

function mount(container, title, opts, data) {
  const box = h('figure.plot', { 'aria-label': title });
  container.append(box);
  const width = () => Math.max(240, box.clientWidth || container.clientWidth || 600);
  const plot = new uPlot({ title, width: width(), height: HEIGHT, ...opts }, data, box);
  new ResizeObserver(() => plot.setSize({ width: width(), height: HEIGHT })).observe(box);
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

// Series with their own xs on one x axis (missing points are null).
export const joinSeries = (tables) => uPlot.join(tables);

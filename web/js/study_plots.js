// The study page's two hand-drawn plots on canvas (uPlot draws lines, not these): a
// heatmap of one controller's cells with a shared colour legend, and box plots with every
// run as a point. Both remember where they drew each cell or point, so a click can name
// the run under the pointer. The numbers come from study_data.js.

import { el } from './dom.js';
import { formatNumber } from './format.js';
import { boxAxisRange, colourAt, cssColour, scalePosition } from './study_data.js';

export const CONTROLLER_COLOURS = { anftsmc: '#d62728', nftsmc: '#2458d3', smc: '#2ca02c' };
const EMPTY_CELL = '#e4e8f0';
const DIVERGED_MARK = '#c62828';
const FONT = '11px system-ui, sans-serif';
const MAX_POINTS = 1500; // per box

// A canvas sized in CSS pixels, drawn at the screen's pixel density.
function prepare(canvas, width, height) {
  const ratio = window.devicePixelRatio || 1;
  canvas.style.width = `${width}px`;
  canvas.style.height = `${height}px`;
  canvas.width = Math.round(width * ratio);
  canvas.height = Math.round(height * ratio);
  const ctx = canvas.getContext('2d');
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, width, height);
  ctx.font = FONT;
  return ctx;
}

function eventPoint(canvas, event) {
  const rect = canvas.getBoundingClientRect();
  return { x: event.clientX - rect.left, y: event.clientY - rect.top };
}

const label = (value) => (typeof value === 'number' ? formatNumber(value) : String(value));

// One controller's heatmap. heat: heatmapCells()'s result; map: one of heat.maps.
// onCell(cell, {row, col}) on a click on a cell that has runs. Returns the canvas.
export function heatmapCanvas(heat, map, { log = false, onCell } = {}) {
  const canvas = el('canvas', { class: 'heatmap', dataset: { controller: map.controller } });
  const rows = map.cells.length;
  const cols = map.cells[0].length;
  const yLabels = heat.y ? heat.y.values.map(label) : [''];
  const xLabels = heat.x ? heat.x.values.map(label) : [''];
  const left = heat.y ? Math.max(...yLabels.map((t) => t.length)) * 6.5 + 12 : 10;
  // The first axis's name goes above the cells: rotated beside two rows it would not fit.
  const top = heat.y ? 20 : 8;
  const cell = Math.max(18, Math.min(56, Math.floor(420 / Math.max(cols, rows))));
  const cellHeight = heat.y ? cell : Math.max(cell, 36);
  // Wide enough for the axis names too (about 6.5 px a character at this font).
  const width = Math.max(left + cols * cell + 10, heat.y ? (heat.y.path.length + 2) * 6.5 + 6 : 0, heat.x ? heat.x.path.length * 6.5 + 10 : 0);
  const height = top + rows * cellHeight + 44;
  const ctx = prepare(canvas, width, height);
  const boxes = [];
  for (let r = 0; r < rows; r += 1) {
    for (let c = 0; c < cols; c += 1) {
      const data = map.cells[r][c];
      const x = left + c * cell;
      // The first axis's first value at the bottom, as on a plot's y axis.
      const y = top + (rows - 1 - r) * cellHeight;
      const t = scalePosition(data.mean, heat.min, heat.max, log);
      ctx.fillStyle = t === null ? EMPTY_CELL : cssColour(colourAt(t));
      ctx.fillRect(x, y, cell - 1, cellHeight - 1);
      if (data.diverged > 0) {
        // A red cross: some run of the cell diverged (its mean is over the others).
        ctx.strokeStyle = DIVERGED_MARK;
        ctx.lineWidth = 2;
        ctx.beginPath();
        ctx.moveTo(x + 3, y + 3);
        ctx.lineTo(x + cell - 4, y + cellHeight - 4);
        ctx.moveTo(x + cell - 4, y + 3);
        ctx.lineTo(x + 3, y + cellHeight - 4);
        ctx.stroke();
      }
      boxes.push({ x, y, w: cell - 1, h: cellHeight - 1, row: r, col: c, cell: data });
    }
  }
  ctx.fillStyle = '#1d2330';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'top';
  const labelEvery = Math.ceil((Math.max(...xLabels.map((t) => t.length)) * 6.5 + 4) / cell);
  xLabels.forEach((text, c) => {
    if (c % labelEvery === 0) ctx.fillText(text, left + c * cell + cell / 2, top + rows * cellHeight + 3);
  });
  if (heat.x) ctx.fillText(heat.x.path, left + (cols * cell) / 2, top + rows * cellHeight + 20);
  if (heat.y) {
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    const every = Math.ceil(14 / cellHeight);
    yLabels.forEach((text, r) => {
      if (r % every === 0) ctx.fillText(text, left - 4, top + (rows - 1 - r) * cellHeight + cellHeight / 2);
    });
    ctx.textAlign = 'left';
    ctx.textBaseline = 'top';
    ctx.fillText(`↑ ${heat.y.path}`, 2, 3);
  }
  const at = (event) => {
    const p = eventPoint(canvas, event);
    return boxes.find((b) => p.x >= b.x && p.x < b.x + b.w && p.y >= b.y && p.y < b.y + b.h);
  };
  canvas.addEventListener('mousemove', (event) => {
    const hit = at(event);
    canvas.style.cursor = hit && hit.cell.runs.length ? 'pointer' : 'default';
    canvas.title = hit ? cellTitle(heat, hit) : '';
  });
  canvas.addEventListener('click', (event) => {
    const hit = at(event);
    if (hit && hit.cell.runs.length && onCell) onCell(hit.cell, { row: hit.row, col: hit.col });
  });
  // For tests and tooling: where each cell is, in CSS pixels.
  canvas.cellBoxes = boxes;
  return canvas;
}

function cellTitle(heat, hit) {
  const parts = [];
  if (heat.y) parts.push(`${heat.y.path} = ${label(heat.y.values[hit.row])}`);
  if (heat.x) parts.push(`${heat.x.path} = ${label(heat.x.values[hit.col])}`);
  const c = hit.cell;
  parts.push(`mean ${formatNumber(c.mean)} over ${c.finished} finished`);
  if (c.diverged) parts.push(`${c.diverged} diverged`);
  if (c.invalid) parts.push(`${c.invalid} invalid`);
  if (c.runs.length) parts.push(`click: open run ${c.runs[0]}`);
  return parts.join(' · ');
}

// The colour scale shared by a study's heatmaps: a bar from min to max with five ticks.
export function colourLegend(min, max, log, metric) {
  const canvas = el('canvas', { class: 'colour-legend' });
  const width = 360;
  const ctx = prepare(canvas, width, 46);
  const barLeft = 10;
  const barWidth = width - 20;
  for (let i = 0; i < barWidth; i += 1) {
    ctx.fillStyle = cssColour(colourAt(i / (barWidth - 1)));
    ctx.fillRect(barLeft + i, 16, 1, 12);
  }
  ctx.fillStyle = '#1d2330';
  ctx.textBaseline = 'top';
  ctx.textAlign = 'left';
  ctx.fillText(`${metric}${log ? ' (log scale)' : ''}; ✕: a run diverged; grey: no value`, barLeft, 1);
  if (min === null) return canvas;
  for (let k = 0; k <= 4; k += 1) {
    const t = k / 4;
    const value = log && min > 0 ? Math.exp(Math.log(min) + t * (Math.log(max) - Math.log(min))) : min + t * (max - min);
    ctx.textAlign = k === 0 ? 'left' : k === 4 ? 'right' : 'center';
    ctx.fillText(formatNumber(value), barLeft + t * barWidth, 31);
    ctx.fillRect(barLeft + t * (barWidth - 1), 28, 1, 3);
  }
  return canvas;
}

// Box plots of one column (e.g. rms.q1) with one box per controller and every run as a
// point; onPoint({index, value}, controller) on a click near a point.
export function boxPlotCanvas(column, groups, { onPoint, nonNegative = false } = {}) {
  const canvas = el('canvas', { class: 'boxplot', dataset: { column } });
  const width = 260;
  const height = 200;
  const ctx = prepare(canvas, width, height);
  const left = 52;
  const right = 8;
  const top = 18;
  const bottom = 22;
  const values = groups.flatMap((g) => g.points.map((p) => p.value));
  ctx.fillStyle = '#1d2330';
  ctx.textBaseline = 'top';
  ctx.textAlign = 'left';
  ctx.fillText(column, 4, 2);
  const hits = [];
  canvas.pointHits = hits;
  if (values.length === 0) {
    ctx.fillStyle = '#667085';
    ctx.fillText('no finished run yet', left, top + 40);
    return canvas;
  }
  const { lo, hi } = boxAxisRange(values, { nonNegative });
  canvas.axisRange = { lo, hi };
  const yOf = (v) => top + (1 - (v - lo) / (hi - lo)) * (height - top - bottom);
  // Axis: five ticks.
  ctx.strokeStyle = '#d9dde5';
  ctx.textAlign = 'right';
  ctx.textBaseline = 'middle';
  ctx.fillStyle = '#667085';
  for (let k = 0; k <= 4; k += 1) {
    const v = lo + (k / 4) * (hi - lo);
    const y = yOf(v);
    ctx.beginPath();
    ctx.moveTo(left, y);
    ctx.lineTo(width - right, y);
    ctx.stroke();
    ctx.fillText(formatNumber(v, 3), left - 4, y);
  }
  const slot = (width - left - right) / groups.length;
  groups.forEach((group, g) => {
    const centre = left + slot * (g + 0.5);
    const colour = CONTROLLER_COLOURS[group.controller] ?? '#444';
    ctx.fillStyle = '#1d2330';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    ctx.fillText(group.controller, centre, height - bottom + 5);
    const box = group.box;
    const half = Math.min(24, slot * 0.3);
    if (box) {
      ctx.strokeStyle = colour;
      ctx.lineWidth = 1.5;
      ctx.fillStyle = `${colour}22`;
      const yq3 = yOf(box.q3);
      const yq1 = yOf(box.q1);
      ctx.fillRect(centre - half, yq3, 2 * half, Math.max(1, yq1 - yq3));
      ctx.strokeRect(centre - half, yq3, 2 * half, Math.max(1, yq1 - yq3));
      ctx.beginPath();
      ctx.moveTo(centre - half, yOf(box.median));
      ctx.lineTo(centre + half, yOf(box.median));
      ctx.moveTo(centre, yq3);
      ctx.lineTo(centre, yOf(box.high));
      ctx.moveTo(centre - half / 2, yOf(box.high));
      ctx.lineTo(centre + half / 2, yOf(box.high));
      ctx.moveTo(centre, yq1);
      ctx.lineTo(centre, yOf(box.low));
      ctx.moveTo(centre - half / 2, yOf(box.low));
      ctx.lineTo(centre + half / 2, yOf(box.low));
      ctx.stroke();
    }
    // Points spread sideways by their run index (stable from one redraw to the next). A
    // big study shows an even subset of them (the box is over all).
    ctx.fillStyle = colour;
    const stride = Math.ceil(group.points.length / MAX_POINTS);
    for (let k = 0; k < group.points.length; k += stride) {
      const point = group.points[k];
      const jitter = ((point.index * 0.618034) % 1) - 0.5;
      const x = centre + jitter * half * 1.6;
      const y = yOf(point.value);
      ctx.globalAlpha = 0.6;
      ctx.beginPath();
      ctx.arc(x, y, 2.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.globalAlpha = 1;
      hits.push({ x, y, point, controller: group.controller });
    }
  });
  const nearest = (event) => {
    const p = eventPoint(canvas, event);
    let best = null;
    let bestDistance = 36; // within 6 px
    for (const h of hits) {
      const d = (h.x - p.x) ** 2 + (h.y - p.y) ** 2;
      if (d <= bestDistance) {
        best = h;
        bestDistance = d;
      }
    }
    return best;
  };
  canvas.addEventListener('mousemove', (event) => {
    const hit = nearest(event);
    canvas.style.cursor = hit ? 'pointer' : 'default';
    canvas.title = hit ? `${hit.controller} run ${hit.point.index}: ${formatNumber(hit.point.value)} (click: open it)` : '';
  });
  canvas.addEventListener('click', (event) => {
    const hit = nearest(event);
    if (hit && onPoint) onPoint(hit.point, hit.controller);
  });
  return canvas;
}

// The live plots: uPlot charts fed from the session's ring buffer, redrawn at most once
// per animation frame and only when new samples arrived, scrolled over an adjustable time
// window. Pausing freezes the view on the whole buffer so it can be zoomed (drag to zoom,
// double-click to zoom out); applied commands are drawn as vertical markers, and on the
// input plot the actuator limits as dotted lines and the saturated instants as shading.

import uPlot from 'uplot';
import { PAPER_LAYOUT, TIME_CHANNEL } from './channels.js';
import { PAPER_COORDINATES } from './vehicle.js';
import { decimateColumns } from './decimate.js';
import { formatTicks } from './format.js';
import { hasLimits, saturatedIntervals } from './saturation.js';

const MIN_CHART_HZ = 10;
// The first eight are the paper vehicle's colours of old; a vehicle with more coordinates
// (up to 20) gets the lighter tones of the same hues after them.
const COLORS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2',
  '#bcbd22', '#7f7f7f', '#aec7e8', '#ff9896', '#98df8a', '#c5b0d5', '#ffbb78', '#9edae5', '#c49c94', '#f7b6d2',
  '#dbdb8d', '#393b79'];
export const coordinateColor = (k) => COLORS[k % COLORS.length];

// Each panel: title and its series (channel, label, colour, dashed). One reference-vs-actual
// panel per coordinate ([{name, unit}], the vehicle's) and one panel per other field with a
// series per coordinate, on the channels of `layout` (channels.js channelLayout).
export function panelDefinitions(coordinates = PAPER_COORDINATES, layout = PAPER_LAYOUT) {
  if (coordinates.length !== layout.coordinates) {
    throw new RangeError(`${coordinates.length} coordinates on a layout of ${layout.coordinates}`);
  }
  const { channelOf } = layout;
  const panels = coordinates.map(({ name, unit }, k) => ({
    id: `coord-${name}`,
    title: `${name} (${unit}): reference vs actual`,
    series: [
      { channel: channelOf('xi_ref', k), label: `${name} ref`, color: '#888', dash: [6, 4] },
      { channel: channelOf('xi', k), label: name, color: coordinateColor(k) },
    ],
  }));
  const perCoordinate = (field, title) => ({
    id: field,
    title,
    series: coordinates.map(({ name }, k) => ({ channel: channelOf(field, k), label: `${field} ${name}`, color: coordinateColor(k) })),
  });
  panels.push(perCoordinate('e', 'tracking error e = xi − xi_ref'));
  panels.push(perCoordinate('u', 'control input u'));
  panels.push({
    id: 'f',
    title: 'disturbance: observer f̂ (solid) vs true f (dashed)',
    series: coordinates.flatMap(({ name }, k) => [
      { channel: channelOf('f', k), label: `f ${name}`, color: coordinateColor(k), dash: [5, 4] },
      { channel: channelOf('f_hat', k), label: `f̂ ${name}`, color: coordinateColor(k) },
    ]),
  });
  panels.push(perCoordinate('s', 'sliding variables s'));
  panels.push({
    id: 'c_hat',
    title: 'adaptive gains ĉ',
    series: [0, 1, 2].map((k) => ({ channel: channelOf('c_hat', k), label: `ĉ${k + 1}`, color: coordinateColor(k) })),
  });
  return panels;
}

function markerPlugin(markers) {
  return {
    hooks: {
      draw: (u) => {
        const { ctx, bbox } = u;
        const min = u.scales.x.min;
        const max = u.scales.x.max;
        ctx.save();
        ctx.strokeStyle = '#b35900';
        ctx.fillStyle = '#b35900';
        ctx.lineWidth = 1.5 * devicePixelRatio;
        ctx.setLineDash([4 * devicePixelRatio, 3 * devicePixelRatio]);
        ctx.font = `${10 * devicePixelRatio}px system-ui, sans-serif`;
        for (const marker of markers) {
          if (marker.t < min || marker.t > max) continue;
          const x = Math.round(u.valToPos(marker.t, 'x', true));
          ctx.beginPath();
          ctx.moveTo(x, bbox.top);
          ctx.lineTo(x, bbox.top + bbox.height);
          ctx.stroke();
          ctx.fillText(marker.label, x + 3 * devicePixelRatio, bbox.top + 10 * devicePixelRatio);
        }
        ctx.restore();
      },
    },
  };
}

// Shades the stretches where an input is at its actuator limit and draws the finite
// limits; `limits` are one number per coordinate (Infinity: none). The input columns are
// the panel's series 1..limits.length.
function saturationPlugin(limits) {
  return {
    hooks: {
      draw: (u) => {
        const { ctx, bbox } = u;
        ctx.save();
        ctx.fillStyle = 'rgba(214, 39, 40, 0.12)';
        for (const [t0, t1] of saturatedIntervals(u.data[0], u.data.slice(1, 1 + limits.length), limits)) {
          const x0 = u.valToPos(t0, 'x', true);
          const x1 = Math.max(u.valToPos(t1, 'x', true), x0 + devicePixelRatio);
          ctx.fillRect(x0, bbox.top, x1 - x0, bbox.height);
        }
        ctx.strokeStyle = '#d62728';
        ctx.lineWidth = devicePixelRatio;
        ctx.setLineDash([2 * devicePixelRatio, 3 * devicePixelRatio]);
        for (const limit of new Set(limits.filter((l) => Number.isFinite(l)))) {
          for (const v of [limit, -limit]) {
            if (v < u.scales.y.min || v > u.scales.y.max) continue;
            const y = Math.round(u.valToPos(v, 'y', true));
            ctx.beginPath();
            ctx.moveTo(bbox.left, y);
            ctx.lineTo(bbox.left + bbox.width, y);
            ctx.stroke();
          }
        }
        ctx.restore();
      },
    },
  };
}

// options: windowSeconds, maxPoints, inputLimits (one per coordinate), onPauseChange,
// coordinates ([{name, unit}], the vehicle's) and layout (the ring's channelLayout).
export class LivePlots {
  constructor(container, ring, options = {}) {
    this.ring = ring;
    this.windowSeconds = options.windowSeconds ?? 10;
    this.maxPoints = options.maxPoints ?? 1500;
    this.paused = false;
    this.dirty = true;
    this.panelsPerFrame = 4;
    this.redraws = 0; // chart redraws so far (the measurement reports redraws per second)
    this.markers = [];
    const coordinates = options.coordinates ?? PAPER_COORDINATES;
    this.inputLimits = options.inputLimits ?? new Array(coordinates.length).fill(Infinity);
    this.onPauseChange = options.onPauseChange ?? (() => {});
    this.panels = panelDefinitions(coordinates, options.layout ?? PAPER_LAYOUT).map((definition) => this.createPanel(container, definition));
    this.visible = new Set(this.panels);
    // Off-screen charts are not redrawn; they catch up when scrolled into view.
    this.observer = new IntersectionObserver((entries) => {
      for (const entry of entries) {
        const panel = this.panels.find((p) => p.node === entry.target);
        if (!panel) continue;
        if (entry.isIntersecting) {
          this.visible.add(panel);
          panel.stale = true;
        } else this.visible.delete(panel);
      }
    });
    for (const panel of this.panels) this.observer.observe(panel.node);
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
  }

  createPanel(container, definition) {
    const node = document.createElement('div');
    node.className = 'plot';
    node.dataset.panel = definition.id;
    container.append(node);
    const width = Math.max(300, node.clientWidth - 8);
    const chart = new uPlot({
      title: definition.title,
      width,
      height: 190,
      pxAlign: false,
      scales: { x: { time: false } },
      legend: { live: false },
      cursor: { sync: { key: 'amsim-live' }, drag: { x: true, y: false, setScale: true } },
      series: [
        { label: 't (s)' },
        ...definition.series.map((s) => ({ label: s.label, stroke: s.color, width: 1.25, dash: s.dash, points: { show: false } })),
      ],
      axes: [{ size: 30 }, { size: 72, values: (u, splits) => formatTicks(splits) }],
      plugins: [markerPlugin(this.markers),
        ...(definition.id === 'u' && hasLimits(this.inputLimits) ? [saturationPlugin(this.inputLimits)] : [])],
      hooks: {
        // A drag selection zooms; zooming a live chart only makes sense frozen.
        setSelect: [(u) => { if (u.select.width > 0 && !this.paused) this.setPaused(true); }],
      },
    }, [[], ...definition.series.map(() => [])], node);
    return { definition, node, chart, channels: [TIME_CHANNEL, ...definition.series.map((s) => s.channel)], scratch: [], stale: true, drawnAt: 0 };
  }

  resize() {
    for (const panel of this.panels) {
      const width = Math.max(300, panel.node.clientWidth - 8);
      if (Math.abs(width - panel.chart.width) > 2) panel.chart.setSize({ width, height: 190 });
    }
  }

  setWindow(seconds) {
    this.windowSeconds = seconds;
    this.invalidate();
  }

  setPaused(paused) {
    if (this.paused === paused) return;
    this.paused = paused;
    this.invalidate();
    if (paused) this.drawFrozen();
    this.onPauseChange(paused);
  }

  addMarker(t, label) {
    this.markers.push({ t, label });
    for (const panel of this.panels) panel.chart.redraw(false, false);
  }

  clear() {
    this.markers.length = 0;
    this.invalidate();
  }

  // New rows are in the ring: redraw on the next frame.
  samplesArrived() {
    this.dirty = true;
  }

  invalidate() {
    this.dirty = true;
    for (const panel of this.panels) panel.stale = true;
  }

  // Called once per animation frame with the time since the previous one; cheap when
  // nothing changed. Redraws at most `panelsPerFrame` charts, oldest first, and adapts that
  // number to how long frames take: on a slow machine every chart still updates, just less
  // often, instead of the whole page dropping below the display's rate.
  render(frameInterval = 16.7) {
    if (this.paused || this.ring.length === 0) return;
    this.adaptBudget(frameInterval);
    if (this.dirty) {
      for (const panel of this.visible) panel.stale = true;
      this.dirty = false;
    }
    const due = [...this.visible].filter((p) => p.stale).sort((a, b) => a.drawnAt - b.drawnAt);
    if (due.length === 0) return;
    const latest = this.ring.last(TIME_CHANNEL);
    const from = Number.isFinite(this.windowSeconds) ? this.ring.lowerBound(TIME_CHANNEL, latest - this.windowSeconds) : 0;
    const to = this.ring.length;
    const now = performance.now();
    for (const panel of due.slice(0, this.panelsPerFrame)) {
      const columns = panel.channels.map((c) => this.ring.view(c, from, to));
      // About one point per pixel is all a line plot can show.
      panel.chart.setData(decimateColumns(columns, Math.min(this.maxPoints, Math.max(200, panel.chart.width)), panel.scratch));
      panel.stale = false;
      panel.drawnAt = now;
      this.redraws += 1;
    }
    for (const panel of this.panels) if (!this.visible.has(panel)) panel.stale = true;
  }

  adaptBudget(frameInterval) {
    // Smoothed frame time; above ~1.2 display frames, draw fewer charts per frame, but never
    // so few that a visible chart updates less than MIN_CHART_HZ times a second.
    this.frameEstimate = 0.9 * (this.frameEstimate ?? 16.7) + 0.1 * Math.min(frameInterval, 100);
    const floor = Math.min(this.panels.length, Math.ceil((this.visible.size * MIN_CHART_HZ * this.frameEstimate) / 1000));
    if (this.frameEstimate > 20) this.panelsPerFrame = Math.max(floor, 1, this.panelsPerFrame - 1);
    else if (this.frameEstimate < 17.5) this.panelsPerFrame = Math.min(this.panels.length, this.panelsPerFrame + 1);
  }

  // Paused: the whole buffer, shown over the current window, ready to zoom.
  drawFrozen() {
    if (this.ring.length === 0) return;
    const latest = this.ring.last(TIME_CHANNEL);
    const first = this.ring.at(TIME_CHANNEL, 0);
    const min = Number.isFinite(this.windowSeconds) ? Math.max(first, latest - this.windowSeconds) : first;
    for (const panel of this.panels) {
      // Copies: the ring keeps filling underneath a frozen chart.
      const columns = panel.channels.map((c) => Float64Array.from(this.ring.view(c)));
      panel.chart.setData(decimateColumns(columns, 4 * this.maxPoints), true);
      if (latest > min) panel.chart.setScale('x', { min, max: latest });
    }
  }

  destroy() {
    this.observer.disconnect();
    this.resizeObserver.disconnect();
    for (const panel of this.panels) panel.chart.destroy();
  }
}

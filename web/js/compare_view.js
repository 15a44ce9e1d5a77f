// The dashboard's `amsim compare`: one scenario run in fast mode by each controller,
// overlaid per coordinate, with the RMS error and chattering table.

import uPlot from 'uplot';
import { api } from './api.js';
import { coordinatesOf } from './vehicle.js';
import { el } from './dom.js';
import { samplesEvery } from './decimate.js';
import { CONVERGENCE_METRICS, convergenceStatus, formatNumber, formatTicks, markedValue, perCoordinate } from './format.js';
import { normaliseControllers } from './gains.js';
import { disturbanceEditor, normalisePresets, presetSelect } from './forms.js';
import { sampleList, samplesToColumns } from './samples.js';
import { showStatus } from './server_status.js';

const CONTROLLERS = ['anftsmc', 'nftsmc', 'smc'];
const COLORS = { anftsmc: '#d62728', nftsmc: '#2458d3', smc: '#2ca02c' };
const TERMINAL = new Set(['finished', 'stopped', 'diverged', 'failed']);
const PLOT_POINTS = 2000;

export async function renderCompareView(app, idsParam) {
  const ids = (idsParam ?? '').split(',').map((s) => s.trim()).filter(Boolean);
  if (ids.length > 0) {
    showComparison(app, ids);
    return;
  }
  const card = el('section', { class: 'card' }, el('h2', {}, 'Compare controllers'), el('p', { class: 'muted' }, 'loading…'));
  app.replaceChildren(card);
  let presets;
  let controllers;
  try {
    [presets, controllers] = await Promise.all([api.presets(), api.controllers()]);
    showStatus('ok', 'server: connected');
  } catch (e) {
    card.append(el('p', { class: 'error' }, `Could not load presets: ${e.message}`));
    showStatus('bad', 'server: offline');
    return;
  }
  const known = normaliseControllers(controllers).map((c) => c.type);
  const laws = CONTROLLERS.filter((c) => known.includes(c));
  const preset = presetSelect(normalisePresets(presets));
  const duration = el('input', { name: 'duration', type: 'number', value: '10', step: 'any', min: '0', style: 'width:6rem' });
  const custom = el('input', { type: 'checkbox', name: 'custom-disturbance' });
  const disturbance = disturbanceEditor([{ type: 'sinusoid', amplitude: 1, omega: 0.5, phase: 0 }]);
  disturbance.node.hidden = true;
  custom.addEventListener('change', () => { disturbance.node.hidden = !custom.checked; });
  const message = el('div', { class: 'error', id: 'compare-error' });
  const run = el('button', { type: 'submit', id: 'run-compare' }, `Run ${laws.join(', ')}`);
  const form = el('form', {},
    el('p', { class: 'muted' }, 'Each controller runs the same scenario (its own default gains) in fast mode; the plots overlay them once all have finished. Each run\'s metrics are checked for convergence at dt/2 and dt/4 beside it (6× its steps); values that are not converged are greyed with ± their estimated error.'),
    el('div', { class: 'row' }, el('label', {}, 'preset', preset), el('label', {}, 'duration (s)', duration)),
    el('h3', {}, el('label', { style: 'flex-direction:row;gap:.4rem;color:inherit' }, custom, 'custom disturbance (otherwise the preset\'s)')),
    disturbance.node,
    el('div', { class: 'row', style: 'margin-top:.8rem' }, run, message));
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    message.textContent = '';
    const scenarioBase = { preset: preset.value };
    if (duration.value.trim() !== '') scenarioBase.duration = Number(duration.value);
    if (custom.checked) {
      const parsed = disturbance.read();
      if (parsed.error) {
        message.textContent = `disturbance: ${parsed.error}`;
        return;
      }
      scenarioBase.disturbance = parsed.value;
    }
    run.disabled = true;
    const created = [];
    try {
      for (const type of laws) {
        const reply = await api.createSession({ scenario: { ...scenarioBase, controller: { type } }, mode: 'fast', convergence: true });
        created.push(String(reply.id));
      }
    } catch (e) {
      message.textContent = e.describe ? e.describe() : e.message;
      run.disabled = false;
      return;
    }
    history.pushState(null, '', `/?compare=${created.join(',')}`);
    showComparison(app, created);
  });
  card.replaceChildren(el('h2', {}, 'Compare controllers'), form);
}

async function showComparison(app, ids) {
  const progress = el('p', { class: 'muted', id: 'compare-progress' }, 'waiting for the runs…');
  const tableNode = el('div', { id: 'compare-table' });
  const plotsNode = el('div', { class: 'plots', id: 'compare-plots' });
  app.replaceChildren(
    el('section', { class: 'card' }, el('h2', {}, `Comparison of sessions ${ids.join(', ')}`), progress, tableNode),
    plotsNode);

  let sessions;
  for (;;) {
    try {
      sessions = await Promise.all(ids.map((id) => api.session(id)));
      showStatus('ok', 'server: connected');
    } catch (e) {
      progress.textContent = `cannot read the sessions: ${e.describe ? e.describe() : e.message}`;
      progress.className = 'error';
      if (e.status === 404) return;
      showStatus('bad', 'server: offline, retrying');
      await new Promise((r) => setTimeout(r, 2000));
      continue;
    }
    progress.textContent = sessions.map((s) => `${s.id} ${controllerName(s)}: ${s.state} at t = ${formatNumber(s.t)} s` +
      (TERMINAL.has(s.state) && s.convergence === null ? ', checking convergence' : '')).join(' · ');
    // The table waits for the convergence checks too (null while one runs).
    if (sessions.every((s) => TERMINAL.has(s.state) && s.convergence !== null)) break;
    await new Promise((r) => setTimeout(r, 500));
  }

  // The runs are of one scenario, so of one vehicle: its coordinates label the table and plots.
  let coordinates;
  try {
    coordinates = commonCoordinates(sessions);
  } catch (e) {
    progress.textContent = e.message;
    progress.className = 'error';
    return;
  }
  tableNode.replaceChildren(comparisonTable(sessions, coordinates.map((c) => c.name)), el('p', { class: 'muted', id: 'compare-convergence' },
    compareConvergenceText(sessions)));
  progress.textContent = sessions.map((s) => `${s.id} ${controllerName(s)}: ${s.state} at t = ${formatNumber(s.t)} s`).join(' · ');
  const runs = await Promise.all(sessions.map(async (s) => {
    // `every` counts retained samples, which the server may already keep thinned.
    const every = samplesEvery(s.history?.retained || s.archive?.samples_stored || s.steps || PLOT_POINTS, PLOT_POINTS);
    const reply = await api.samples(s.id, { every, format: 'json' });
    return { session: s, columns: samplesToColumns(sampleList(reply), ['xi', 'xi_ref'], coordinates.length) };
  }));
  coordinates.forEach(({ name, unit }, k) => plotsNode.append(overlayPlot(name, unit, k, runs)));
  plotsNode.dataset.ready = 'true';
}

// One line for the three checks: how many checked values each run has that are not
// converged, or what happened to its check.
function compareConvergenceText(sessions) {
  const parts = sessions.map((s) => {
    const status = convergenceStatus(s);
    if (status.state !== 'checked') return `${controllerName(s)}: ${status.text}`;
    return `${controllerName(s)} ${status.bad} of ${status.total}`;
  });
  return 'Convergence checked at dt/2 and dt/4 beside each run (6× its steps); metric values not converged to 1% ' +
    `(greyed, with ± their estimated error; settling time and chattering are not checked): ${parts.join(', ')}.`;
}

function controllerName(session) {
  return session.controller ?? session.scenario?.controller?.type ?? '?';
}

// The sessions' coordinates, when every session has the same; an Error naming the two
// that differ otherwise.
function commonCoordinates(sessions) {
  const lists = sessions.map((s) => coordinatesOf(s));
  const key = (list) => list.map((c) => c.name).join(',');
  const other = lists.findIndex((list) => key(list) !== key(lists[0]));
  if (other > 0) throw new Error(`sessions ${sessions[0].id} and ${sessions[other].id} have different vehicles (${key(lists[0])} vs ${key(lists[other])}): they cannot be overlaid`);
  return lists[0];
}

function comparisonTable(sessions, names) {
  const rows = [];
  for (const [metric, label] of [['rms', 'RMS error'], ['chattering', 'chattering']]) {
    const values = sessions.map((s) => perCoordinate(s.metrics?.[metric], names));
    const checked = CONVERGENCE_METRICS.includes(metric);
    sessions.forEach((s, i) => {
      const report = checked && s.convergence && !s.convergence.error ? perCoordinate(s.convergence[metric], names) : null;
      rows.push(el('tr', {},
        el('th', {}, `${label}: ${controllerName(s)}${s.state !== 'finished' ? ` (${s.state})` : ''}`),
        names.map((_, k) => {
          const column = values.map((v) => v[k]).filter(Number.isFinite);
          const best = column.length > 1 && values[i][k] === Math.min(...column);
          const mark = markedValue(values[i][k], report ? report[k] : undefined);
          return el('td', {
            class: mark.unconverged ? 'num unconverged' : 'num',
            style: best ? 'font-weight:700' : undefined,
            title: mark.title || undefined,
            dataset: { controller: controllerName(s), metric, coordinate: names[k] },
          }, mark.text);
        })));
    });
  }
  return el('table', { class: 'metrics' },
    el('thead', {}, el('tr', {}, el('th', {}, 'smallest per coordinate in bold'), names.map((c) => el('th', { class: 'num' }, c)))),
    el('tbody', {}, rows));
}

function overlayPlot(name, unit, k, runs) {
  const node = el('div', { class: 'plot', dataset: { panel: `compare-${name}` } });
  // Every run has its own time grid; uPlot wants one x array, so join them.
  const times = [...new Set(runs.flatMap((r) => Array.from(r.columns.t)))].sort((a, b) => a - b);
  const lookup = (run, field) => {
    const map = new Map();
    run.columns.t.forEach((t, i) => map.set(t, run.columns.fields[field][k][i]));
    return times.map((t) => (map.has(t) ? map.get(t) : null));
  };
  const data = [times, lookup(runs[0], 'xi_ref'), ...runs.map((r) => lookup(r, 'xi'))];
  const series = [
    { label: 't (s)' },
    { label: 'reference', stroke: '#888', dash: [6, 4], spanGaps: true, points: { show: false } },
    ...runs.map((r) => ({ label: controllerName(r.session), stroke: COLORS[controllerName(r.session)] ?? '#555', width: 1.25, spanGaps: true, points: { show: false } })),
  ];
  requestAnimationFrame(() => {
    new uPlot({
      title: `${name} (${unit})`,
      width: Math.max(300, node.clientWidth - 8),
      height: 220,
      scales: { x: { time: false } },
      legend: { live: false },
      axes: [{}, { size: 72, values: (u, splits) => formatTicks(splits) }],
      cursor: { sync: { key: 'amsim-compare' } },
      series,
    }, data, node);
  });
  return node;
}

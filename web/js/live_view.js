// One session live at /?session=<id>: plots, metrics, 3D view, live tuning, export, and a
// telemetry socket that reconnects when it drops or the server restarts.

import { api } from './api.js';
import { ColumnRing } from './ring_buffer.js';
import { CHANNEL_COUNT, COORDINATES, TIME_CHANNEL } from './channels.js';
import { el, setText, downloadBlob } from './dom.js';
import { classifyMessage, sampleProblem, storeSample } from './frames.js';
import { sampleList } from './samples.js';
import { formatLateness, formatNumber, formatSimTime, metricsTable } from './format.js';
import { normaliseControllers } from './gains.js';
import { disturbanceEditor, gainFromErrorPath, gainsGrid } from './forms.js';
import { LivePlots } from './plots.js';
import { ReconnectingStream } from './stream.js';
import { showStatus } from './server_status.js';
import { VehicleView, webglSupport } from './view3d.js';
import { controllerOf, lateSeconds } from './sessions_view.js';

const RING_CAPACITY = 16384; // > 4 min at 60 Hz; older samples stay on the server
const WINDOWS = [['5', 5], ['10', 10], ['20', 20], ['60', 60], ['all', Infinity]];
const TERMINAL = new Set(['finished', 'stopped', 'diverged', 'failed']);
const LOG_LINES = 200;

// Sim time a command took effect, from a PATCH reply or an event.
export function appliedTime(message) {
  if (!message || typeof message !== 'object') return undefined;
  for (const key of ['applied_t', 'applied_at', 't_applied', 't']) {
    if (typeof message[key] === 'number') return message[key];
  }
  if (message.command) return appliedTime(message.command);
  return undefined;
}

export async function renderLiveView(app, id, requestedHz) {
  const ring = new ColumnRing(CHANNEL_COUNT, RING_CAPACITY);
  let session;
  try {
    session = await api.session(id);
  } catch (e) {
    app.replaceChildren(el('section', { class: 'card' }, el('h2', {}, `Session ${id}`), el('p', { class: 'error', id: 'live-error' }, e.describe ? e.describe() : e.message), el('a', { href: '/' }, 'back to sessions')));
    return;
  }

  // Header: identity, state and controls.
  const fields = {
    state: el('span', { class: 'state', id: 'session-state' }),
    t: el('span', { id: 'session-t' }),
    lateness: el('span'),
    lost: el('span', { id: 'lost-frames' }, '0'),
    samples: el('span', { id: 'sample-count' }, '0'),
  };
  const control = (action, label) => el('button', {
    class: 'secondary', dataset: { action },
    onclick: async () => {
      try {
        await api.control(id, action);
        refreshSession();
      } catch (e) {
        log(`${action} rejected: ${e.describe ? e.describe() : e.message}`);
      }
    },
  }, label);
  const csvLink = el('a', { href: api.samplesUrl(id, { format: 'csv' }), download: `amsim-session-${id}.csv`, id: 'export-csv', class: 'status-line' }, 'export samples (CSV)');
  const summaryButton = el('button', { class: 'secondary', id: 'export-summary', onclick: exportSummary }, 'summary (JSON)');
  const header = el('section', { class: 'card' },
    el('div', { class: 'toolbar' },
      el('h2', { style: 'margin:0' }, `Session ${id}`),
      el('span', { class: 'muted' }, `${controllerOf(session)} · ${session.mode ?? ''}${session.mode === 'realtime' && session.rate ? ` ×${session.rate}` : ''}`),
      fields.state,
      el('span', { class: 'status-line' }, 't = ', fields.t),
      el('span', { class: 'status-line muted' }, 'lateness ', fields.lateness),
      el('span', { class: 'status-line muted' }, 'samples ', fields.samples, ' · lost ', fields.lost),
      el('span', { class: 'spacer' }),
      control('pause', 'pause'), control('resume', 'resume'), control('stop', 'stop')));

  // Plot toolbar.
  const windowSelect = el('select', { id: 'plot-window' }, WINDOWS.map(([label, seconds]) => el('option', { value: label, selected: seconds === 10 }, label === 'all' ? 'whole buffer' : `${label} s`)));
  const freeze = el('button', { class: 'secondary', id: 'plot-pause' }, 'pause plots');
  const plotsNode = el('div', { class: 'plots', id: 'plots' });
  const plotCard = el('section', {},
    el('div', { class: 'toolbar' },
      el('label', { style: 'flex-direction:row;align-items:center;gap:.4rem' }, 'time window', windowSelect),
      freeze,
      el('span', { class: 'spacer' }),
      csvLink, summaryButton),
    el('p', { class: 'muted', style: 'margin:-.4rem 0 .5rem;font-size:.8rem' }, 'On a plot: drag to zoom (pauses the plots), double-click to zoom out, click a legend entry to hide that series.'),
    plotsNode);

  // Sidebar: 3D, metrics, tuning, log.
  const sceneNode = el('div', { class: 'scene', id: 'scene' });
  const metricsNode = el('div', { id: 'metrics' }, el('p', { class: 'muted' }, 'waiting for metrics…'));
  const logNode = el('div', { class: 'log', id: 'event-log' });
  const tuningNode = el('div', { id: 'tuning' });
  const sidebar = el('aside', {},
    el('section', { class: 'card' }, el('h3', {}, '3D view'), sceneNode),
    el('section', { class: 'card' }, el('h3', {}, 'Live tuning'), tuningNode),
    el('section', { class: 'card' }, el('h3', {}, 'Events'), logNode));
  const main = el('div', {}, el('section', { class: 'card' }, el('h3', {}, 'Metrics so far'), metricsNode), plotCard);
  app.replaceChildren(header, el('div', { class: 'live-layout' }, main, sidebar));

  function log(text) {
    logNode.prepend(el('div', {}, text));
    while (logNode.childElementCount > LOG_LINES) logNode.lastElementChild.remove();
  }

  const plots = new LivePlots(plotsNode, ring, {
    windowSeconds: 10,
    onPauseChange: (paused) => { freeze.textContent = paused ? 'resume live plots' : 'pause plots'; },
  });
  windowSelect.addEventListener('change', () => {
    plots.setWindow(WINDOWS.find(([label]) => label === windowSelect.value)[1]);
    if (plots.paused) plots.drawFrozen();
  });
  freeze.addEventListener('click', () => plots.setPaused(!plots.paused));

  let vehicle = null;
  const webgl = webglSupport();
  if (webgl) {
    vehicle = new VehicleView(sceneNode, ring, session.scenario?.model, webgl);
    const g = vehicle.geometry;
    sceneNode.append(el('div', { class: 'note' },
      `green: reference position · blue: trail${g.scale > 1 ? ` · arm drawn ×${formatNumber(g.scale, 3)} (links ${g.trueLengths.map((l) => `${l * 1000} mm`).join(', ')})` : ''}`));
  } else {
    sceneNode.append(el('p', { class: 'muted' }, 'WebGL is not available in this browser; the 3D view is off.'));
  }

  // Markers from both the PATCH reply and the stream's event: draw each once.
  const markerKeys = new Set();
  function markApplied(t, label) {
    if (typeof t !== 'number') return;
    const key = `${label}@${t}`;
    if (markerKeys.has(key)) return;
    markerKeys.add(key);
    plots.addMarker(t, label);
  }

  // Tuning replies say when a change is queued for; the stream's command event confirms it.
  const commands = { listeners: new Set(), seen: new Map() };
  buildTuning(tuningNode, session, id, { log, markApplied, commands });

  const metricsView = metricsTableView(metricsNode);

  // Telemetry.
  let lostFrames = 0;
  let state = session.state;
  function handleEvent(event) {
    if (event.type === 'lost') {
      // The server reports this client's running total.
      lostFrames = typeof event.lost === 'number' ? event.lost : lostFrames;
      setText(fields.lost, String(lostFrames));
      return;
    }
    if (event.type === 'state' && typeof event.state === 'string') {
      state = event.state;
      setText(fields.state, state);
      fields.state.dataset.state = state;
      log(`state → ${state} at t = ${formatNumber(event.t)}${event.reason ? `: ${event.reason}` : ''}`);
      if (event.metrics) metricsView.update(event.metrics);
      return;
    }
    if (event.type === 'command' && event.command) {
      const c = event.command;
      if (c.status === 'applied' && (c.kind === 'gains' || c.kind === 'disturbance')) markApplied(c.t, c.kind);
      commands.seen.set(c.seq, c);
      commands.listeners.forEach((listener) => listener(c));
      log(`${c.kind} #${c.seq} ${c.status} at t = ${formatNumber(c.t)}`);
      return;
    }
    log(`${event.type}${event.message || event.reason ? `: ${event.message ?? event.reason}` : ''}`);
  }
  // The stream rate: ?hz= in the page address, else the session's own default.
  const hz = Number(requestedHz) > 0 ? Number(requestedHz) : session.stream_hz ?? 30;
  const stream = new ReconnectingStream(api.streamUrl(id, hz), {
    onMessage: (text) => {
      const message = classifyMessage(text);
      if (message.kind === 'sample') {
        if (storeSample(ring, message.frame)) plots.samplesArrived();
      } else if (message.kind === 'event') handleEvent(message.event);
      else log(`ignored a message: ${message.reason}`);
    },
    onStatus: (s, text) => showStatus(s, text),
    shouldReconnect: async () => {
      try {
        const current = await api.session(id, 3000);
        if (TERMINAL.has(current.state)) {
          showStatus('ok', `stream: ended (session ${current.state})`);
          return false;
        }
        return true;
      } catch (e) {
        if (e.status === 404) {
          showStatus('bad', `session ${id} no longer exists (server restarted?)`);
          log(`session ${id} is gone from the server: ${e.message}`);
          return false;
        }
        return true;
      }
    },
  });
  // What happened before the page opened (or while it was away): the newest minute of the
  // server's retained history, thinned to the stream rate, then the live stream on top.
  await backfill(ring, id, session, hz).catch((e) => log(`history unavailable: ${e.message}`));
  plots.samplesArrived();
  stream.start();

  // Handles for the browser tests and for inspecting a run from the devtools console.
  window.amsimLive = { ring, plots, vehicle, session: () => session, lostFrames: () => lostFrames };

  // Render loop: all drawing happens here, once per frame.
  let previousFrame = performance.now();
  let frameCount = 0;
  function frame(now) {
    const interval = now - previousFrame;
    previousFrame = now;
    plots.render(interval);
    // The 3D view at half the display rate: motion reads fine at 30 Hz and WebGL without a
    // GPU (software rendering) is costly.
    if (vehicle && (frameCount++ & 1) === 0) vehicle.render();
    const t = ring.last(TIME_CHANNEL);
    if (t !== undefined) setText(fields.t, formatSimTime(t));
    setText(fields.samples, String(ring.written));
    requestAnimationFrame(frame);
  }
  requestAnimationFrame(frame);

  // Metrics, state and lateness from the session resource, once a second.
  let refreshTimer = null;
  async function refreshSession() {
    try {
      session = await api.session(id);
      state = session.state;
      setText(fields.state, state ?? '');
      fields.state.dataset.state = state ?? '';
      const late = session.lateness;
      setText(fields.lateness, late && typeof late === 'object' ? `${formatLateness(late.last)} (p99 ${formatLateness(late.p99)})` : formatLateness(lateSeconds(late)));
      if (session.metrics) metricsView.update(session.metrics);
      if (TERMINAL.has(state) && stream.stopped === false && !stream.socket) stream.stop();
    } catch (e) {
      if (e.status === 404) {
        setText(fields.state, 'gone');
        clearInterval(refreshTimer);
      }
    }
  }
  refreshTimer = setInterval(refreshSession, 1000);
  refreshSession();

  async function exportSummary() {
    try {
      const summary = await api.session(id);
      downloadBlob(`amsim-session-${id}-summary.json`, `${JSON.stringify(summary, null, 2)}\n`, 'application/json');
    } catch (e) {
      log(`export failed: ${e.message}`);
    }
  }
}

async function backfill(ring, id, session, hz) {
  const everySteps = session.history?.every_steps;
  const dt = session.dt;
  if (!(everySteps > 0 && dt > 0 && session.t > 0)) return;
  const historyHz = 1 / (everySteps * dt);
  const every = Math.max(1, Math.round(historyHz / hz));
  const from = Math.max(0, session.t - 60);
  const reply = await api.samples(id, { from, every, format: 'json' });
  for (const sample of sampleList(reply)) {
    if (!sampleProblem(sample)) storeSample(ring, sample);
  }
}

// A table: one row per metric, one column per coordinate; cells updated in place.
function metricsTableView(node) {
  let cells = null;
  return {
    update(metrics) {
      const rows = metricsTable(metrics);
      const key = rows.map((r) => r.key).join();
      if (!cells || cells.key !== key) {
        const body = rows.map((r) => el('tr', {}, el('th', {}, r.label), r.cells.map(() => el('td', { class: 'num' }))));
        node.replaceChildren(el('table', { class: 'metrics' },
          el('thead', {}, el('tr', {}, el('th', {}, ''), COORDINATES.map((c) => el('th', { class: 'num' }, c)))),
          el('tbody', {}, body)));
        cells = { key, rows: body.map((tr) => [...tr.querySelectorAll('td')]) };
      }
      rows.forEach((r, i) => r.cells.forEach((text, k) => setText(cells.rows[i][k], text)));
    },
  };
}

// Shows a tuning command's progress: queued for a sim time, then applied (from the event).
function trackCommand(resultNode, commands, markApplied, reply, what) {
  const reported = reply?.command ?? reply;
  // The stream's event can arrive before the HTTP reply.
  const command = commands.seen.get(reported?.seq) ?? reported;
  const t = appliedTime(command);
  if (command?.status === 'applied') {
    showResult(resultNode, true, `${what} applied at t = ${formatSimTime(t)}`);
    markApplied(t, command.kind);
    return;
  }
  showResult(resultNode, true, `${what} queued, takes effect at t = ${formatSimTime(t)}`);
  const listener = (c) => {
    if (c.seq !== command?.seq) return;
    if (c.status === 'applied') showResult(resultNode, true, `${what} applied at t = ${formatSimTime(c.t)}`);
    else showResult(resultNode, false, `${what} ${c.status}`);
    commands.listeners.delete(listener);
  };
  commands.listeners.add(listener);
}

async function buildTuning(node, session, id, { log, markApplied, commands }) {
  let controllers = [];
  try {
    controllers = normaliseControllers(await api.controllers());
  } catch (e) {
    node.append(el('p', { class: 'error' }, `gain table unavailable: ${e.message}`));
    return;
  }
  const type = controllerOf(session);
  const entry = controllers.find((c) => c.type === type);
  const grid = gainsGrid(entry ? entry.gains : [], session.gains ?? {});
  const gainsResult = el('div', { id: 'gains-result', class: 'status-line' });
  const applyGains = el('button', { id: 'apply-gains' }, 'apply gains');
  applyGains.addEventListener('click', async () => {
    const { patch, errors } = grid.read();
    if (Object.keys(errors).length) {
      showResult(gainsResult, false, 'Fix the marked gains.');
      return;
    }
    if (Object.keys(patch).length === 0) {
      showResult(gainsResult, false, 'No gain changed.');
      return;
    }
    try {
      const reply = await api.patchGains(id, patch);
      grid.acceptValues(patch);
      grid.showErrors({});
      trackCommand(gainsResult, commands, markApplied, reply, Object.keys(patch).join(', '));
      log(`gains ${JSON.stringify(patch)} sent`);
    } catch (e) {
      showResult(gainsResult, false, `rejected: ${e.describe ? e.describe() : e.message}`);
      const gain = gainFromErrorPath(e.path);
      if (gain) grid.showErrors({ [gain]: e.message });
    }
  });

  const disturbance = disturbanceEditor(session.disturbance ?? session.scenario?.disturbance ?? []);
  const disturbanceResult = el('div', { id: 'disturbance-result', class: 'status-line' });
  const applyDisturbance = el('button', { id: 'apply-disturbance' }, 'apply disturbance');
  applyDisturbance.addEventListener('click', async () => {
    const parsed = disturbance.read();
    if (parsed.error) {
      showResult(disturbanceResult, false, parsed.error);
      return;
    }
    try {
      const reply = await api.patchDisturbance(id, parsed.value);
      trackCommand(disturbanceResult, commands, markApplied, reply, 'disturbance');
      log('disturbance sent');
    } catch (e) {
      showResult(disturbanceResult, false, `rejected: ${e.describe ? e.describe() : e.message}`);
    }
  });

  node.replaceChildren(
    el('p', { class: 'muted' }, `${type}: changed gains are sent as a partial object and applied between steps.`),
    grid.node,
    el('div', { class: 'row', style: 'margin:.5rem 0' }, applyGains, gainsResult),
    el('h3', {}, 'Disturbance (replaces the whole disturbance)'),
    disturbance.node,
    el('div', { class: 'row', style: 'margin-top:.5rem' }, applyDisturbance, disturbanceResult));
}

function showResult(node, ok, text) {
  node.className = `status-line ${ok ? 'ok' : 'error'}`;
  node.textContent = text;
}

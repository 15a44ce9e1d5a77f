// One session at /?session=<id>: header and run controls, plots, metrics, 3D view, live
// tuning, events and export. This file builds the page and draws it; what feeds it lives
// elsewhere: a running or paused session's telemetry in telemetry_controller.js, an ended
// or archived run's recorded samples in recorded_run_loader.js, the tuning panel in
// live_tuning.js. Both feeders talk to the page through the same `view` hooks.

import { api } from './api.js';
import { ColumnRing } from './ring_buffer.js';
import { TIME_CHANNEL, channelLayout } from './channels.js';
import { coordinatesOf, vehicleOf } from './vehicle.js';
import { el, setText, downloadBlob, showResult } from './dom.js';
import { controllerHint, controllerLinkText, convergenceStatus, formatLateness, formatSimTime, metricsTable } from './format.js';
import { LivePlots } from './plots.js';
import { actuatorLimits } from './saturation.js';
import { VehicleView, webglSupport } from './view3d.js';
import { controllerOf, lateSeconds, replayAndOpen } from './sessions_view.js';
import { CommandFeed } from './commands.js';
import { archiveStatusText, canReplay, csvQuery, isArchived, isReadOnly, readOnlyNote } from './run_state.js';
import { buildTuning } from './live_tuning.js';
import { TelemetryController } from './telemetry_controller.js';
import { loadRecordedRun } from './recorded_run_loader.js';

const RING_CAPACITY = 16384; // > 4 min at 60 Hz; older samples stay on the server
const WINDOWS = [['5', 5], ['10', 10], ['20', 20], ['60', 60], ['all', Infinity]];
const LOG_LINES = 200;

export async function renderLiveView(app, id, requestedHz) {
  let session;
  // The vehicle's coordinates (its description's, else the paper's 8) size every frame,
  // plot and table of the page.
  let coordinates;
  try {
    session = await api.session(id);
    coordinates = coordinatesOf(session);
  } catch (e) {
    app.replaceChildren(el('section', { class: 'card' }, el('h2', {}, `Session ${id}`), el('p', { class: 'error', id: 'live-error' }, e.describe ? e.describe() : e.message), el('a', { href: '/' }, 'back to sessions')));
    return;
  }
  const coordinateNames = coordinates.map((c) => c.name);
  const layout = channelLayout(coordinates.length);
  const ring = new ColumnRing(layout.channelCount, RING_CAPACITY);
  // A run that has ended (or that only the archive still holds) cannot change: its samples
  // are loaded once and nothing streams or polls.
  const readOnly = isReadOnly(session);
  // Only a live run has one.
  let telemetry = null;

  // Header: identity, state and controls.
  const fields = {
    state: el('span', { class: 'state', id: 'session-state' }),
    reason: el('span', { class: 'muted status-line', id: 'session-reason' }),
    t: el('span', { id: 'session-t' }),
    lateness: el('span'),
    lost: el('span', { id: 'lost-frames' }, '0'),
    samples: el('span', { id: 'sample-count' }, '0'),
    archive: el('span', { class: 'muted status-line', id: 'archive-status' }),
    controllerLink: el('span', { class: 'muted status-line', id: 'controller-link' }),
    controllerHint: el('div', { class: 'muted', id: 'controller-hint', hidden: true }),
  };
  const control = (action, label) => el('button', {
    class: 'secondary', dataset: { action },
    onclick: async () => {
      try {
        await api.control(id, action);
        if (telemetry) telemetry.refreshSession();
      } catch (e) {
        log(`${action} rejected: ${e.describe ? e.describe() : e.message}`);
      }
    },
  }, label);
  const controls = [control('pause', 'pause'), control('resume', 'resume'), control('stop', 'stop')];
  const replayResult = el('span', { class: 'status-line', id: 'replay-result' });
  const replayButton = (buttonId, label, body, title) => el('button', {
    id: buttonId, title,
    onclick: async (event) => {
      // currentTarget is only set while the event is dispatched, not after the await.
      const button = event.currentTarget;
      button.disabled = true;
      showResult(replayResult, true, 'starting the replay…');
      try {
        await replayAndOpen(id, body);
      } catch (e) {
        showResult(replayResult, false, `replay failed: ${e.describe ? e.describe() : e.message}`);
        button.disabled = false;
      }
    },
  }, label);
  const replayActions = el('span', { id: 'replay-actions', class: 'row', style: 'gap:.4rem;align-items:center', hidden: true },
    replayButton('replay', 'Replay', undefined, 'the same scenario and commands as a new session, run as this one was'),
    replayButton('replay-fast', 'Replay fast', { mode: 'fast' }, 'the same run as fast as possible'),
    replayResult);
  const csvLink = el('a', { href: api.samplesUrl(id, csvQuery(session)), download: `amsim-session-${id}.csv`, id: 'export-csv', class: 'status-line' }, 'export samples (CSV)');
  const summaryButton = el('button', { class: 'secondary', id: 'export-summary', onclick: exportSummary }, 'summary (JSON)');
  // The whole run in one file (description, command log, every archived sample).
  const runExport = el('a', { href: api.exportUrl(id), download: `amsim-run-${id}.json`, id: 'export-run', class: 'status-line', hidden: true }, 'export run (JSON)');
  // The same run for Foxglove or Lichtblick (docs/foxglove.md).
  const mcapExport = el('a', { href: api.exportUrl(id, 'mcap'), download: `amsim-run-${id}.mcap`, id: 'export-mcap', class: 'status-line', hidden: true }, 'MCAP');
  const archivedTag = el('span', { class: 'tag', id: 'archived-tag', hidden: !isArchived(session) }, 'archived');
  const header = el('section', { class: 'card' },
    el('div', { class: 'toolbar' },
      el('h2', { style: 'margin:0' }, `Session ${id}`),
      archivedTag,
      el('span', { class: 'muted' }, `${controllerOf(session)} · ${session.mode ?? ''}${session.mode === 'realtime' && session.rate ? ` ×${session.rate}` : ''}`),
      session.replay_of ? el('span', { class: 'muted status-line' }, 'replay of ', el('a', { href: `/?session=${encodeURIComponent(session.replay_of)}` }, session.replay_of)) : null,
      fields.state, fields.reason,
      el('span', { class: 'status-line' }, 't = ', fields.t),
      el('span', { class: 'status-line muted' }, 'lateness ', fields.lateness),
      el('span', { class: 'status-line muted' }, 'samples ', fields.samples, ' · lost ', fields.lost),
      fields.controllerLink,
      el('span', { class: 'spacer' }),
      controls),
    el('div', { class: 'toolbar', style: 'margin:0' }, replayActions, el('span', { class: 'spacer' }), fields.archive),
    fields.controllerHint);

  // Plot toolbar. A read-only run opens on all of it, a live one on the newest seconds.
  const initialWindow = readOnly ? Infinity : 10;
  const windowSelect = el('select', { id: 'plot-window' }, WINDOWS.map(([label, seconds]) => el('option', { value: label, selected: seconds === initialWindow }, label === 'all' ? 'whole buffer' : `${label} s`)));
  const freeze = el('button', { class: 'secondary', id: 'plot-pause' }, 'pause plots');
  const plotsNode = el('div', { class: 'plots', id: 'plots' });
  const plotCard = el('section', {},
    el('div', { class: 'toolbar' },
      el('label', { style: 'flex-direction:row;align-items:center;gap:.4rem' }, 'time window', windowSelect),
      freeze,
      el('span', { class: 'spacer' }),
      csvLink, runExport, mcapExport, summaryButton),
    el('p', { class: 'muted', style: 'margin:-.4rem 0 .5rem;font-size:.8rem' }, 'On a plot: drag to zoom (pauses the plots), double-click to zoom out, click a legend entry to hide that series.'),
    plotsNode);

  // Sidebar: 3D, metrics, tuning, log.
  const sceneNode = el('div', { class: 'scene', id: 'scene' });
  const metricsNode = el('div', { id: 'metrics' }, el('p', { class: 'muted' }, 'waiting for metrics…'));
  const convergenceNode = el('p', { class: 'muted', id: 'convergence-status' });
  const logNode = el('div', { class: 'log', id: 'event-log' });
  const tuningNote = el('p', { class: 'read-only-note', id: 'read-only-note', hidden: true });
  const tuningNode = el('div', { id: 'tuning' });
  const sidebar = el('aside', {},
    el('section', { class: 'card' }, el('h3', {}, '3D view'), sceneNode),
    el('section', { class: 'card' }, el('h3', {}, 'Live tuning'), tuningNote, tuningNode),
    el('section', { class: 'card' }, el('h3', {}, 'Events'), logNode));
  const main = el('div', {}, el('section', { class: 'card' }, el('h3', {}, readOnly ? 'Metrics' : 'Metrics so far'), metricsNode, convergenceNode), plotCard);
  app.replaceChildren(header, el('div', { class: 'live-layout' }, main, sidebar));

  function log(text) {
    logNode.prepend(el('div', {}, text));
    while (logNode.childElementCount > LOG_LINES) logNode.lastElementChild.remove();
  }

  const plots = new LivePlots(plotsNode, ring, {
    windowSeconds: initialWindow,
    inputLimits: actuatorLimits(session.scenario, coordinates.length),
    coordinates,
    layout,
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
    vehicle = new VehicleView(sceneNode, ring, session.scenario?.model, { ...webgl, vehicle: vehicleOf(session), layout });
    const scale = vehicle.scaleNote();
    sceneNode.append(el('div', { class: 'note' }, `green: reference position · blue: trail${scale ? ` · ${scale}` : ''}`));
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

  // The telemetry reports applied commands here; the tuning panel waits on it for its own.
  const commands = new CommandFeed();
  let tuningLocked = false;
  const lockTuning = () => {
    for (const input of tuningNode.querySelectorAll('input, textarea, select, button')) input.disabled = true;
  };
  // The gain table arrives later than a run can end: lock it then too.
  buildTuning(tuningNode, session, id, { log, markApplied, commands, coordinates: coordinateNames }).then(() => { if (tuningLocked) lockTuning(); });

  const metricsView = metricsTableView(metricsNode, coordinateNames);
  // The convergence check runs beside a fast session (when it was asked for): its verdict
  // marks the metrics once it arrives.
  function showConvergence(s) {
    const status = convergenceStatus(s);
    convergenceNode.textContent = status.text;
    convergenceNode.dataset.state = status.state;
    metricsView.setConvergence(status.state === 'checked' ? s.convergence : null);
    return status.state;
  }
  (async () => {
    let s = session;
    while (showConvergence(s) === 'pending' && document.body.contains(convergenceNode)) {
      await new Promise((r) => setTimeout(r, 1000));
      try {
        s = await api.session(id);
      } catch {
        // the server is restarting or the session is gone: keep the last word
      }
    }
  })();

  // The run can no longer change (it ended while watched, or it was read only from the
  // start): no tuning or run controls, Replay and the whole-run export instead.
  function showReadOnly(current) {
    tuningNote.textContent = readOnlyNote(current);
    tuningNote.hidden = false;
    tuningLocked = true;
    lockTuning();
    for (const button of controls) button.disabled = true;
    replayActions.hidden = !canReplay(current);
    runExport.hidden = false;
    mcapExport.hidden = false;
    csvLink.href = api.samplesUrl(id, csvQuery(current));
  }

  function showStateBadge(state) {
    setText(fields.state, state);
    fields.state.dataset.state = state;
  }

  function showState(current) {
    showStateBadge(current.state ?? '');
    setText(fields.reason, current.reason ? `(${current.reason})` : '');
    setText(fields.archive, archiveStatusText(current.archive));
    setText(fields.controllerLink, controllerLinkText(current.controller_link));
    const hint = controllerHint({ ...current, id }, location);
    fields.controllerHint.hidden = !hint;
    setText(fields.controllerHint, hint);
    const late = current.lateness;
    setText(fields.lateness, late && typeof late === 'object' ? `${formatLateness(late.last)} (p99 ${formatLateness(late.p99)})` : formatLateness(lateSeconds(late)));
  }

  // Teardown when the page switches to the archived view of this run.
  let tornDown = false;
  let frameRequest = 0;
  function switchToArchived() {
    if (tornDown) return;
    tornDown = true;
    if (telemetry) telemetry.close();
    cancelAnimationFrame(frameRequest);
    plots.destroy();
    if (vehicle) vehicle.destroy();
    renderLiveView(app, id, requestedHz);
  }

  // What the telemetry and the recorded-run loader may do to the page.
  const view = {
    log,
    markApplied,
    showReadOnly,
    showState,
    showStateBadge,
    switchToArchived,
    samplesArrived: () => plots.samplesArrived(),
    traceRecorded: () => { if (vehicle) vehicle.traceRecorded(); },
    showMetrics: (metrics) => metricsView.update(metrics),
    showNoMetrics: (text) => metricsNode.replaceChildren(el('p', { class: 'muted' }, text)),
    showLostFrames: (count) => setText(fields.lost, String(count)),
  };

  showState(session);
  if (readOnly) {
    await loadRecordedRun({ id, session, ring, view, layout });
  } else {
    telemetry = new TelemetryController({ id, session, ring, requestedHz, view, commands, layout });
    await telemetry.start();
  }

  // Handles for the browser tests and for inspecting a run from the devtools console.
  window.amsimLive = {
    ring, layout, coordinates, plots, vehicle, readOnly,
    session: () => (telemetry ? telemetry.session : session),
    lostFrames: () => (telemetry ? telemetry.lostFrames : 0),
    streaming: () => telemetry !== null && telemetry.streaming,
  };

  // Render loop: all drawing happens here, once per frame.
  let previousFrame = performance.now();
  let frameCount = 0;
  function frame(now) {
    if (tornDown) return;
    const interval = now - previousFrame;
    previousFrame = now;
    plots.render(interval);
    // The 3D view at half the display rate: motion reads fine at 30 Hz and WebGL without a
    // GPU (software rendering) is costly.
    if (vehicle && (frameCount++ & 1) === 0) vehicle.render();
    const t = ring.last(TIME_CHANNEL);
    if (t !== undefined) setText(fields.t, formatSimTime(t));
    setText(fields.samples, String(ring.written));
    frameRequest = requestAnimationFrame(frame);
  }
  frameRequest = requestAnimationFrame(frame);

  if (telemetry) telemetry.startPolling();

  async function exportSummary() {
    try {
      const summary = await api.session(id);
      downloadBlob(`amsim-session-${id}-summary.json`, `${JSON.stringify(summary, null, 2)}\n`, 'application/json');
    } catch (e) {
      log(`export failed: ${e.message}`);
    }
  }
}

// A table: one row per metric, one column per coordinate (`names`); cells updated in place.
function metricsTableView(node, names) {
  let cells = null;
  let last = null;
  let convergence = null;
  return {
    setConvergence(report) {
      convergence = report;
      if (last) this.update(last);
    },
    update(metrics) {
      last = metrics;
      const rows = metricsTable(metrics, convergence, names);
      const key = rows.map((r) => r.key).join();
      if (!cells || cells.key !== key) {
        const body = rows.map((r) => el('tr', {}, el('th', {}, r.label), r.cells.map(() => el('td', { class: 'num' }))));
        node.replaceChildren(el('table', { class: 'metrics' },
          el('thead', {}, el('tr', {}, el('th', {}, ''), names.map((c) => el('th', { class: 'num' }, c)))),
          el('tbody', {}, body)));
        cells = { key, rows: body.map((tr) => [...tr.querySelectorAll('td')]) };
      }
      rows.forEach((r, i) => r.cells.forEach((text, k) => {
        const td = cells.rows[i][k];
        setText(td, text);
        const mark = r.marks[k];
        td.classList.toggle('unconverged', mark.unconverged);
        if (mark.title) td.title = mark.title;
        else td.removeAttribute('title');
      }));
    },
  };
}

// The live view's tuning panel: the controller's gains and the disturbance editor, sent as
// PATCH .../gains and .../disturbance. A change is applied between steps, so the reply only
// says when it is queued for; the stream's command event says when it applied.

import { api } from './api.js';
import { el, showResult } from './dom.js';
import { formatSimTime } from './format.js';
import { normaliseControllers } from './gains.js';
import { disturbanceEditor, gainFromErrorPath, gainsGrid } from './forms.js';
import { controllerOf } from './sessions_view.js';
import { appliedTime } from './commands.js';

// Fills `node` once the gain table has arrived (it takes a request, so the view is drawn
// without it first). `commands` is the CommandFeed the telemetry reports to; `markApplied`
// draws a change on the plots; `coordinates` are the vehicle's names (per-coordinate gains).
export async function buildTuning(node, session, id, { log, markApplied, commands, coordinates }) {
  let controllers = [];
  try {
    controllers = normaliseControllers(await api.controllers());
  } catch (e) {
    node.append(el('p', { class: 'error' }, `gain table unavailable: ${e.message}`));
    return;
  }
  const type = controllerOf(session);
  const entry = controllers.find((c) => c.type === type);
  const grid = gainsGrid(entry ? entry.gains : [], session.gains ?? {}, coordinates);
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

// Shows a tuning command's progress: queued for a sim time, then applied (from the event).
function trackCommand(resultNode, commands, markApplied, reply, what) {
  const reported = reply?.command ?? reply;
  // The stream's event can arrive before the HTTP reply.
  const command = commands.reportedEntry(reported?.seq) ?? reported;
  const t = appliedTime(command);
  if (command?.status === 'applied') {
    showResult(resultNode, true, `${what} applied at t = ${formatSimTime(t)}`);
    markApplied(t, command.kind);
    return;
  }
  showResult(resultNode, true, `${what} queued, takes effect at t = ${formatSimTime(t)}`);
  const unsubscribe = commands.subscribe((c) => {
    if (c.seq !== command?.seq) return;
    if (c.status === 'applied') showResult(resultNode, true, `${what} applied at t = ${formatSimTime(appliedTime(c))}`);
    else showResult(resultNode, false, `${what} ${c.status}`);
    unsubscribe();
  });
}

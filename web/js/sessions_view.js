// The front page: every session with its state and controls, and the new-session form.

import { api } from './api.js';
import { el, setText } from './dom.js';
import { formatLateness, formatSimTime } from './format.js';
import { normaliseControllers } from './gains.js';
import { controllerSelect, disturbanceEditor, externalControllerEditor, gainFromErrorPath, gainsGrid, normalisePresets, presetSelect } from './forms.js';
import { showStatus } from './server_status.js';
import { canReplay, hasEnded, isArchived } from './run_state.js';

// GET /api/sessions as an array whatever the container shape.
export function normaliseSessions(response) {
  if (Array.isArray(response)) return response;
  if (response && Array.isArray(response.sessions)) return response.sessions;
  return [];
}

export function controllerOf(session) {
  return session.controller ?? session.scenario?.controller?.type ?? session.gains_type ?? '';
}

// Reruns a run (scenario and command log) as a new session and opens its live view.
// `body` may set mode and rate; without them the replay runs as the original did.
export async function replayAndOpen(id, body) {
  const created = await api.replay(id, body);
  location.assign(`/?session=${encodeURIComponent(created.id)}`);
}

export async function renderSessionsView(app) {
  const formCard = el('section', { class: 'card', id: 'new-session' }, el('h2', {}, 'New session'), el('p', { class: 'muted' }, 'loading presets and controllers…'));
  const listBody = el('tbody');
  const listError = el('div', { class: 'error', id: 'list-error' });
  const listCard = el('section', { class: 'card' },
    el('h2', {}, 'Sessions'),
    listError,
    el('table', { id: 'sessions' },
      el('thead', {}, el('tr', {}, ['id', 'state', 'controller', 'mode', 'sim time', 'lateness', ''].map((h) => el('th', {}, h)))),
      listBody));
  app.replaceChildren(formCard, listCard);

  pollSessions(listBody, listError);
  try {
    const [presets, controllers] = await Promise.all([api.presets(), api.controllers()]);
    buildNewSessionForm(formCard, normalisePresets(presets), normaliseControllers(controllers));
  } catch (e) {
    formCard.append(el('p', { class: 'error' }, `Could not load the form: ${e.message}. Reload when the server is up.`));
  }
}

// Gains a preset gives `type`: its own when the preset uses that law, else none (a
// different law starts from that law's defaults).
export function presetGains(preset, type) {
  const controller = preset?.scenario?.controller;
  return controller && controller.type === type ? controller.gains ?? {} : {};
}

function buildNewSessionForm(card, presets, controllers) {
  const preset = presetSelect(presets);
  const chosenPreset = () => presets.find((p) => p.name === preset.value);
  const initialType = chosenPreset()?.scenario?.controller?.type;
  const controller = controllerSelect(controllers, controllers.some((c) => c.type === initialType) ? initialType : controllers[0]?.type);
  const mode = el('select', { name: 'mode' }, el('option', { value: 'realtime' }, 'real time'), el('option', { value: 'fast' }, 'as fast as possible'));
  const rate = el('input', { name: 'rate', type: 'number', value: '1', step: 'any', min: '0', style: 'width:6rem' });
  const duration = el('input', { name: 'duration', type: 'number', value: '10', step: 'any', min: '0', style: 'width:6rem', title: 'simulated seconds; empty runs until stopped' });
  const streamHz = el('input', { name: 'stream_hz', type: 'number', value: '30', step: '1', min: '1', style: 'width:5rem' });
  const customDisturbance = el('input', { type: 'checkbox', name: 'custom-disturbance' });
  const disturbance = disturbanceEditor([]);
  disturbance.node.hidden = true;
  customDisturbance.addEventListener('change', () => { disturbance.node.hidden = !customDisturbance.checked; });
  const gainsHolder = el('div');
  const message = el('div', { class: 'error', id: 'form-error' });
  let grid;
  let external = null;  // the external controller's settings, when that is the choice

  function showGains() {
    const entry = controllers.find((c) => c.type === controller.value);
    if (controller.value === 'external') {
      external = externalControllerEditor(entry);
      grid = gainsGrid([], {});
      gainsHolder.replaceChildren(external.node);
      return;
    }
    external = null;
    grid = gainsGrid(entry ? entry.gains : [], presetGains(chosenPreset(), controller.value));
    gainsHolder.replaceChildren(el('h3', {}, `Gains of ${controller.value}${entry?.label && entry.label !== entry.type ? ` (${entry.label})` : ''}`), grid.node);
  }
  function showPreset() {
    const scenario = chosenPreset()?.scenario;
    if (scenario && typeof scenario.duration === 'number') duration.value = String(scenario.duration);
    if (scenario && Array.isArray(scenario.disturbance)) disturbance.set(scenario.disturbance);
    showGains();
  }
  controller.addEventListener('change', showGains);
  preset.addEventListener('change', showPreset);
  showPreset();

  const start = el('button', { type: 'submit', id: 'start-session' }, 'Start session');
  const form = el('form', {},
    el('div', { class: 'row' },
      el('label', {}, 'preset', preset),
      el('label', {}, 'controller', controller),
      el('label', {}, 'mode', mode),
      el('label', {}, 'rate (× real time)', rate),
      el('label', {}, 'duration (s)', duration),
      el('label', {}, 'stream (Hz)', streamHz)),
    gainsHolder,
    el('h3', {}, el('label', { style: 'flex-direction:row;gap:.4rem;color:inherit' }, customDisturbance, 'edit the disturbance (otherwise the preset\'s)')),
    disturbance.node,
    el('div', { class: 'row', style: 'margin-top:.8rem' }, start, message));

  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    message.textContent = '';
    // Only gains changed from what the preset gives, so the scenario stays the preset's.
    const gains = grid.read();
    if (Object.keys(gains.errors).length) {
      message.textContent = 'Fix the marked gains.';
      return;
    }
    const scenario = { preset: preset.value, controller: external ? external.read() : { type: controller.value, gains: gains.patch } };
    // An empty duration is null: the session runs until stopped.
    scenario.duration = duration.value.trim() === '' ? null : Number(duration.value);
    if (customDisturbance.checked) {
      const parsed = disturbance.read();
      if (parsed.error) {
        message.textContent = `disturbance: ${parsed.error}`;
        return;
      }
      scenario.disturbance = parsed.value;
    }
    const body = { scenario, mode: mode.value, stream_hz: Number(streamHz.value) };
    if (mode.value === 'realtime') body.rate = Number(rate.value);
    start.disabled = true;
    try {
      const created = await api.createSession(body);
      location.assign(`/?session=${encodeURIComponent(created.id)}`);
    } catch (e) {
      message.textContent = e.describe ? e.describe() : e.message;
      const gain = gainFromErrorPath(e.path);
      if (gain) grid.showErrors({ [gain]: e.message });
      start.disabled = false;
    }
  });

  card.replaceChildren(el('h2', {}, 'New session'), form);
}

function pollSessions(tbody, errorNode) {
  const rows = new Map();
  async function refresh() {
    try {
      const sessions = normaliseSessions(await api.sessions());
      showStatus('ok', 'server: connected');
      const seen = new Set();
      for (const s of sessions) {
        const id = String(s.id);
        seen.add(id);
        let row = rows.get(id);
        if (!row) {
          row = sessionRow(id, refresh, errorNode);
          rows.set(id, row);
          tbody.append(row.node);
        }
        row.update(s);
      }
      for (const [id, row] of rows) {
        if (!seen.has(id)) {
          row.node.remove();
          rows.delete(id);
        }
      }
    } catch (e) {
      showStatus('bad', `server: offline (${e.message}); retrying`);
    }
  }
  refresh();
  setInterval(refresh, 1000);
}

function sessionRow(id, refresh, errorNode) {
  const cells = { state: el('td', { class: 'state' }), controller: el('td'), mode: el('td'), t: el('td', { class: 'num' }), lateness: el('td', { class: 'num' }) };
  const perform = {
    delete: () => api.deleteSession(id),
    // Navigates away on success: the new session's live view.
    replay: () => replayAndOpen(id),
  };
  const act = (action, label, cls = 'secondary') => el('button', {
    class: cls,
    dataset: { action },
    onclick: async () => {
      errorNode.textContent = '';
      try {
        await (perform[action] ?? (() => api.control(id, action)))();
      } catch (e) {
        errorNode.textContent = `${action} ${id}: ${e.describe ? e.describe() : e.message}`;
      }
      refresh();
    },
  }, label);
  const buttons = {
    pause: act('pause', 'pause'), resume: act('resume', 'resume'), stop: act('stop', 'stop'),
    replay: act('replay', 'replay'), delete: act('delete', 'delete', 'danger'),
  };
  const archivedTag = el('span', { class: 'tag', dataset: { tag: 'archived' }, title: 'kept in the run archive: read only, replayable' }, 'archived');
  const origin = el('span', { class: 'muted replay-of' });
  const node = el('tr', { dataset: { session: id } },
    el('td', {}, el('a', { href: `/?session=${encodeURIComponent(id)}` }, id), ' ', archivedTag, origin),
    cells.state, cells.controller, cells.mode, cells.t, cells.lateness,
    el('td', {}, Object.values(buttons)));
  return {
    node,
    update(s) {
      const archived = isArchived(s);
      node.dataset.archived = String(archived);
      archivedTag.hidden = !archived;
      if (origin.dataset.of !== (s.replay_of ?? '')) {
        origin.dataset.of = s.replay_of ?? '';
        origin.replaceChildren(...(s.replay_of ? [' replay of ', el('a', { href: `/?session=${encodeURIComponent(s.replay_of)}` }, s.replay_of)] : []));
      }
      setText(cells.state, s.state ?? '');
      cells.state.dataset.state = s.state ?? '';
      cells.state.title = s.reason ?? '';
      setText(cells.controller, controllerOf(s));
      setText(cells.mode, s.mode === 'realtime' && s.rate !== undefined ? `realtime ×${s.rate}` : s.mode ?? '');
      setText(cells.t, formatSimTime(s.t));
      setText(cells.lateness, formatLateness(lateSeconds(s.lateness)));
      // An archived run cannot be controlled (the server answers 409), only replayed or deleted.
      buttons.pause.disabled = archived || s.state !== 'running';
      buttons.resume.disabled = archived || s.state !== 'paused';
      buttons.stop.disabled = archived || hasEnded(s);
      buttons.replay.disabled = !canReplay(s);
      buttons.replay.title = canReplay(s) ? 'run the same scenario and commands again as a new session' : 'a run can be replayed once it has ended';
    },
  };
}

// Lateness may be a number (s) or an object with the current value and percentiles.
export function lateSeconds(lateness) {
  if (typeof lateness === 'number') return lateness;
  if (lateness && typeof lateness === 'object') return lateness.last ?? lateness.current ?? lateness.p99 ?? lateness.max;
  return undefined;
}

// The front page: the sessions, one page at a time (newest first, searchable and filtered),
// with their state and controls, and the new-session form.

import { api } from './api.js';
import { el, setText } from './dom.js';
import { formatLateness, formatSimTime } from './format.js';
import { normaliseControllers } from './gains.js';
import { coordinateNamesOf } from './vehicle.js';
import { controllerSelect, disturbanceEditor, externalControllerEditor, gainFromErrorPath, gainsGrid, normalisePresets, presetSelect } from './forms.js';
import { showStatus } from './server_status.js';
import { canReplay, hasEnded, isArchived } from './run_state.js';
import { createPager, debounce, LISTED_STATES, listParams, pageText } from './session_list_query.js';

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
  const list = sessionList();
  app.replaceChildren(formCard, list.card);

  list.start();
  try {
    const [presets, controllers] = await Promise.all([api.presets(), api.controllers()]);
    const normalised = normaliseControllers(controllers);
    list.offerControllers(normalised.map((c) => c.type));
    buildNewSessionForm(formCard, normalisePresets(presets), normalised);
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
  // On by default: a fast run of a built-in law is checked at dt/2 and dt/4 beside it, so
  // its page can mark the digits that are not converged.
  const convergence = el('input', { type: 'checkbox', name: 'convergence', checked: true,
    title: 'runs the scenario again at dt/2 and dt/4 beside the session (6× its steps, on their own threads) and marks the metrics that are not converged' });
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
    // A per-coordinate gain takes one number per coordinate of the preset's vehicle.
    grid = gainsGrid(entry ? entry.gains : [], presetGains(chosenPreset(), controller.value), coordinateNamesOf(chosenPreset()?.scenario));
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
      el('label', {}, 'stream (Hz)', streamHz),
      el('label', {}, 'convergence check (fast runs)', convergence)),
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
    // The check needs a finite duration and a built-in law (an external one cannot be rerun).
    if (mode.value === 'fast' && !external && convergence.checked && scenario.duration !== null) body.convergence = true;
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

// The list card: filters, the page of sessions (polled every second, so states and new
// sessions show up) and the pager. Filters and paging ask the server for one page only.
function sessionList() {
  const option = (value, label) => el('option', { value }, label);
  const search = el('input', { type: 'search', id: 'sessions-search', placeholder: 'search id or name', 'aria-label': 'search sessions by id or scenario name', style: 'width:14rem' });
  const state = el('select', { id: 'sessions-state', 'aria-label': 'state' }, option('', 'any state'), LISTED_STATES.map((s) => option(s, s)));
  const controller = el('select', { id: 'sessions-controller', 'aria-label': 'controller' }, option('', 'any controller'));
  const archived = el('select', { id: 'sessions-archived', 'aria-label': 'live or archived' },
    option('', 'live and archived'), option('false', 'live only'), option('true', 'archived only'));
  const previous = el('button', { class: 'secondary', id: 'sessions-prev', title: 'newer sessions' }, '‹ newer');
  const next = el('button', { class: 'secondary', id: 'sessions-next', title: 'older sessions' }, 'older ›');
  const range = el('span', { class: 'muted', id: 'sessions-range' });
  const errorNode = el('div', { class: 'error', id: 'list-error' });
  const tbody = el('tbody');
  const empty = el('tr', { id: 'sessions-empty', hidden: true }, el('td', { colspan: 7, class: 'muted' }, 'no sessions match'));
  const card = el('section', { class: 'card' },
    el('h2', {}, 'Sessions'),
    el('div', { class: 'toolbar' }, search, state, controller, archived, el('span', { class: 'spacer' }), range, previous, next),
    errorNode,
    el('table', { id: 'sessions' },
      el('thead', {}, el('tr', {}, ['id', 'state', 'controller', 'mode', 'sim time', 'lateness', ''].map((h) => el('th', {}, h)))),
      tbody));

  const pager = createPager();
  const rows = new Map();
  let nextCursor = null;
  let latest = 0;  // only the newest request's answer is shown (answers may cross)
  // The filters in force: taken from the inputs when they change (the search once typing
  // pauses), so a poll in between asks for the page it showed.
  const readFilters = () => ({ state: state.value, controller: controller.value, archived: archived.value, search: search.value });
  let filters = readFilters();

  async function refresh() {
    const asked = ++latest;
    const params = listParams({ cursor: pager.cursor, ...filters });
    let page;
    try {
      page = await api.sessionsPage(params);
      showStatus('ok', 'server: connected');
    } catch (e) {
      if (asked !== latest) return;
      if (e.status === 400) errorNode.textContent = `list: ${e.describe ? e.describe() : e.message}`;
      else showStatus('bad', `server: offline (${e.message}); retrying`);
      return;
    }
    if (asked !== latest) return;
    const sessions = normaliseSessions(page);
    // A page emptied by deletions: show the one before it.
    if (!sessions.length && pager.hasPrevious) {
      pager.previous();
      refresh();
      return;
    }
    showPage(sessions);
    nextCursor = page?.next_cursor ?? null;
    const total = typeof page?.total === 'number' ? page.total : sessions.length;
    setText(range, pageText(pager.index, sessions.length, total));
    previous.disabled = !pager.hasPrevious;
    next.disabled = !nextCursor;
  }

  // The page's rows in the server's order, reusing the rows of sessions still shown.
  function showPage(sessions) {
    const seen = new Set();
    const ordered = [];
    for (const s of sessions) {
      const id = String(s.id);
      seen.add(id);
      let row = rows.get(id);
      if (!row) {
        row = sessionRow(id, refresh, errorNode);
        rows.set(id, row);
      }
      row.update(s);
      ordered.push(row.node);
    }
    for (const [id, row] of rows) {
      if (!seen.has(id)) {
        row.node.remove();
        rows.delete(id);
      }
    }
    const current = [...tbody.children].filter((n) => n !== empty);
    if (current.length !== ordered.length || current.some((n, i) => n !== ordered[i])) tbody.replaceChildren(...ordered, empty);
    else if (!empty.isConnected) tbody.append(empty);
    empty.hidden = sessions.length > 0;
  }

  const filtersChanged = () => {
    errorNode.textContent = '';
    filters = readFilters();
    pager.reset();
    refresh();
  };
  search.addEventListener('input', debounce(filtersChanged, 250));
  for (const select of [state, controller, archived]) select.addEventListener('change', filtersChanged);
  previous.addEventListener('click', () => { pager.previous(); refresh(); });
  next.addEventListener('click', () => { pager.next(nextCursor); refresh(); });

  return {
    card,
    start() {
      refresh();
      setInterval(refresh, 1000);
    },
    // The filter offers the server's laws, and external control.
    offerControllers(types) {
      for (const type of [...types, 'external'])
        if (![...controller.options].some((o) => o.value === type)) controller.append(option(type, type));
    },
  };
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

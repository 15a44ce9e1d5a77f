// The study page (/?studies, /?studies=<id>): the new-study form, the list of studies with
// their progress, and the selected study: live progress, a heatmap of a chosen metric per
// controller over the grid, box plots of each coordinate's RMS and the divergence fraction
// per controller, a click on a cell or point opening that run as a session, and the CSV.

import { api } from './api.js';
import { el, setText } from './dom.js';
import { formatNumber } from './format.js';
import { normaliseControllers } from './gains.js';
import { normalisePresets, presetSelect } from './forms.js';
import { showStatus } from './server_status.js';
import { StudyFeed } from './study_feed.js';
import {
  COMMON_PATHS, DISTRIBUTION_PARAMETERS, STUDY_CONTROLLERS, boxPlotData, buildStudySpec, divergenceByController,
  fieldOfErrorPath, heatmapCells, metricColumns, progressText, rowObjects,
} from './study_data.js';
import { CONTROLLER_COLOURS, boxPlotCanvas, colourLegend, heatmapCanvas } from './study_plots.js';

const GRID_AXES = 2;
const MAX_RANDOM_AXES = 8;
const RESULTS_EVERY_MS = 1500;
const POLL_MS = 1000;

export async function renderStudiesView(app, selectedId) {
  const formCard = el('section', { class: 'card', id: 'new-study' }, el('h2', {}, 'New study'), el('p', { class: 'muted' }, 'loading presets and controllers…'));
  const listError = el('div', { class: 'error', id: 'studies-error' });
  const listBody = el('tbody');
  const listCard = el('section', { class: 'card' },
    el('h2', {}, 'Studies'),
    listError,
    el('table', { id: 'studies' },
      el('thead', {}, el('tr', {}, ['id', 'state', 'progress', 'controllers', 'parameters', 'created', ''].map((h) => el('th', {}, h)))),
      listBody));
  const detail = el('section', { class: 'card', id: 'study-detail', hidden: true });
  app.replaceChildren(formCard, listCard, detail);

  const page = new StudiesPage(listBody, listError, detail);
  window.amsimStudies = page;
  page.start(selectedId);
  try {
    const [presets, controllers] = await Promise.all([api.presets(), api.controllers()]);
    const known = normaliseControllers(controllers).map((c) => c.type);
    buildStudyForm(formCard, normalisePresets(presets), STUDY_CONTROLLERS.filter((c) => known.includes(c)), (study) => page.select(String(study.id), study));
  } catch (e) {
    formCard.append(el('p', { class: 'error' }, `Could not load the form: ${e.message}. Reload when the server is up.`));
  }
}

// One input with its error line under it; `key` is the field key of study_data.js.
// A group of several inputs (the controller checkboxes) is a div: a label holds one input.
function field(fields, key, caption, input, tag = 'label') {
  const error = el('span', { class: 'field-error', dataset: { errorFor: key } });
  fields[key] = { input, error };
  return el(tag, { class: 'field', dataset: { field: key } }, caption, input, error);
}

function buildStudyForm(card, presets, controllers, onCreated) {
  const fields = {};
  const paths = el('datalist', { id: 'study-paths' }, COMMON_PATHS.map((p) => el('option', { value: p })));
  const preset = presetSelect(presets);
  const duration = el('input', { name: 'duration', type: 'text', value: '5', style: 'width:6rem', title: 'simulated seconds of each run; empty: the preset\'s' });
  const controllerBoxes = controllers.map((type) => el('input', { type: 'checkbox', name: 'controller', value: type, checked: true }));
  const controllerGroup = el('span', { class: 'checks' }, controllerBoxes.map((box) => el('label', { class: 'check' }, box, box.value)));
  const samples = el('input', { name: 'samples', type: 'text', value: '1', style: 'width:5rem', title: 'random draws per controller and grid point' });
  const seed = el('input', { name: 'seed', type: 'text', value: '0', style: 'width:5rem' });

  const gridRows = Array.from({ length: GRID_AXES }, (_, i) => {
    const path = el('input', { name: `grid-path-${i}`, list: 'study-paths', placeholder: i === 0 ? 'controller.gains.k' : 'uncertainty.M_scale', style: 'width:14rem' });
    const values = el('input', { name: `grid-values-${i}`, placeholder: '20, 40, 60  or  20:60:3', style: 'width:14rem', title: 'a comma list, or start:stop:count (count evenly spaced values, both ends included)' });
    return {
      path, values,
      node: el('div', { class: 'row axis-row' }, el('span', { class: 'axis-caption' }, `grid axis ${i + 1}`),
        field(fields, `grid.${i}.path`, 'path', path), field(fields, `grid.${i}.values`, 'values', values)),
    };
  });

  const randomHolder = el('div');
  const randomRows = [];
  function addRandomRow() {
    const i = randomRows.length;
    const path = el('input', { name: `random-path-${i}`, list: 'study-paths', placeholder: 'initial.xi[2]', style: 'width:14rem' });
    const dist = el('select', { name: `random-dist-${i}` }, Object.keys(DISTRIBUTION_PARAMETERS).map((d) => el('option', { value: d }, d)));
    const a = el('input', { name: `random-a-${i}`, style: 'width:6rem' });
    const b = el('input', { name: `random-b-${i}`, style: 'width:6rem' });
    const aLabel = field(fields, `random.${i}.a`, 'low', a);
    const bLabel = field(fields, `random.${i}.b`, 'high', b);
    const names = () => {
      const [first, second] = DISTRIBUTION_PARAMETERS[dist.value];
      aLabel.firstChild.textContent = first;
      bLabel.firstChild.textContent = second;
    };
    dist.addEventListener('change', names);
    const node = el('div', { class: 'row axis-row' }, el('span', { class: 'axis-caption' }, `random ${i + 1}`),
      field(fields, `random.${i}.path`, 'path', path), el('label', {}, 'distribution', dist), aLabel, bLabel);
    randomRows.push({ path, dist, a, b });
    randomHolder.append(node);
    addRandom.disabled = randomRows.length >= MAX_RANDOM_AXES;
  }
  const addRandom = el('button', { type: 'button', class: 'secondary', id: 'add-random', onclick: addRandomRow }, '+ random parameter');
  addRandomRow();

  const message = el('div', { class: 'error', id: 'study-form-error' });
  const start = el('button', { type: 'submit', id: 'start-study' }, 'Start study');
  const form = el('form', { id: 'study-form' },
    paths,
    el('p', { class: 'muted' }, 'Every chosen controller runs every grid point, samples times with fresh random draws (the same draws for each controller). Runs go at a lower priority than real-time sessions.'),
    el('div', { class: 'row' },
      field(fields, 'preset', 'base preset', preset),
      field(fields, 'duration', 'duration (s)', duration),
      field(fields, 'controllers', 'controllers', controllerGroup, 'div'),
      field(fields, 'samples', 'samples', samples),
      field(fields, 'seed', 'seed', seed)),
    el('h3', {}, 'Grid (up to two axes)'),
    gridRows.map((r) => r.node),
    el('h3', {}, 'Random parameters'),
    randomHolder,
    addRandom,
    el('div', { class: 'row', style: 'margin-top:.8rem' }, start, message));

  const readForm = () => ({
    preset: preset.value,
    duration: duration.value,
    controllers: controllerBoxes.filter((b) => b.checked).map((b) => b.value),
    grid: gridRows.map((r) => ({ path: r.path.value, values: r.values.value })),
    random: randomRows.map((r) => ({ path: r.path.value, dist: r.dist.value, a: r.a.value, b: r.b.value })),
    samples: samples.value,
    seed: seed.value,
  });
  function showErrors(errors) {
    for (const [key, f] of Object.entries(fields)) {
      const text = errors[key] ?? '';
      f.error.textContent = text;
      f.input.classList.toggle('invalid', Boolean(text));
    }
  }

  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    message.textContent = '';
    const state = readForm();
    const { spec, errors } = buildStudySpec(state);
    showErrors(errors);
    if (Object.keys(errors).length) {
      message.textContent = 'Fix the marked fields.';
      return;
    }
    start.disabled = true;
    try {
      const created = await api.createStudy(spec);
      onCreated(created);
    } catch (e) {
      // The server's message goes next to the field its path names; what was typed stays.
      const key = fieldOfErrorPath(e.path, state);
      message.textContent = e.describe ? e.describe() : e.message;
      if (key) showErrors({ [key]: e.message });
    } finally {
      start.disabled = false;
    }
  });
  card.replaceChildren(el('h2', {}, 'New study'), form);
}

// The list, the selected study and its live updates.
class StudiesPage {
  constructor(listBody, listError, detail) {
    this.listBody = listBody;
    this.listError = listError;
    this.detailNode = detail;
    this.rows = new Map();
    this.selected = null; // {id, study, results, view}
    this.pollTimer = null;
    this.feed = new StudyFeed(api.controlSocketUrl(), {
      onStudy: (event) => this.onStudyEvent(event),
      onDeleted: (id) => this.onDeleted(id),
      onLive: (live) => this.onLive(live),
    });
  }

  start(selectedId) {
    this.refreshList();
    this.feed.start();
    this.schedulePoll();
    if (selectedId) this.select(selectedId);
  }

  // Without the socket: the list every 3 polls, the selected study every poll.
  schedulePoll() {
    let tick = 0;
    clearInterval(this.pollTimer);
    this.pollTimer = setInterval(() => {
      if (this.feed.live) return;
      tick += 1;
      if (tick % 3 === 1) this.refreshList();
      if (this.selected && this.selected.study?.state === 'running') this.refreshSelected();
    }, POLL_MS);
  }

  onLive(live) {
    showStatus(live ? 'ok' : 'warn', live ? 'server: connected · studies: live' : 'studies: polling (no live socket)');
    if (live) {
      // Whatever happened while the socket was down.
      this.refreshList();
      if (this.selected) this.refreshSelected();
    }
  }

  async refreshList() {
    try {
      const reply = await api.studies();
      this.listError.textContent = '';
      const studies = reply?.studies ?? [];
      const seen = new Set();
      studies.forEach((brief, position) => {
        const id = String(brief.id);
        seen.add(id);
        const row = this.rowFor(id);
        row.update(brief);
        // The list can be the first to know that the selected study ended (its final event
        // came while the socket was reconnecting): then fetch the whole study.
        const shown = this.selected?.id === id ? this.selected.study : null;
        if (shown && shown.state === 'running' && brief.state && brief.state !== 'running') this.refreshSelected();
        // Newest first, as the server lists them.
        if (this.listBody.children[position] !== row.node) this.listBody.insertBefore(row.node, this.listBody.children[position] ?? null);
      });
      for (const [id, row] of this.rows) {
        if (!seen.has(id)) {
          row.node.remove();
          this.rows.delete(id);
        }
      }
      if (!this.feed.live) showStatus('warn', 'server: connected · studies: polling');
    } catch (e) {
      this.listError.textContent = `Could not list the studies: ${e.describe ? e.describe() : e.message}`;
      showStatus('bad', `server: offline (${e.message}); retrying`);
    }
  }

  rowFor(id) {
    let row = this.rows.get(id);
    if (row) return row;
    const cells = { state: el('td', { class: 'state' }), progress: el('td', { class: 'num' }), controllers: el('td'), parameters: el('td'), created: el('td') };
    const cancel = el('button', { class: 'secondary', dataset: { action: 'cancel' }, onclick: () => this.act(id, 'cancel') }, 'cancel');
    const remove = el('button', { class: 'danger', dataset: { action: 'delete' }, onclick: () => this.act(id, 'delete') }, 'delete');
    const link = el('a', { href: `/?studies=${encodeURIComponent(id)}`, onclick: (event) => { event.preventDefault(); this.select(id); } }, id);
    const node = el('tr', { dataset: { study: id } }, el('td', {}, link), cells.state, cells.progress, cells.controllers, cells.parameters, cells.created, el('td', {}, cancel, remove));
    row = {
      node,
      brief: {},
      update: (brief) => {
        row.brief = { ...row.brief, ...brief };
        const b = row.brief;
        setText(cells.state, b.state ?? '');
        cells.state.dataset.state = b.state ?? '';
        setText(cells.progress, `${b.runs_done ?? 0} / ${b.runs_total ?? 0}`);
        if (b.controllers) setText(cells.controllers, b.controllers.join(', '));
        if (b.parameters) setText(cells.parameters, b.parameters.join(', '));
        // Unix seconds (an ISO text is read as well).
        if (b.created) setText(cells.created, new Date(typeof b.created === 'number' ? b.created * 1000 : b.created).toLocaleString());
        cancel.disabled = b.state !== 'running';
        node.classList.toggle('selected', this.selected?.id === id);
      },
    };
    this.rows.set(id, row);
    return row;
  }

  async act(id, action) {
    this.listError.textContent = '';
    try {
      if (action === 'cancel') this.applyStudy(await api.cancelStudy(id));
      else {
        await api.deleteStudy(id);
        this.onDeleted(id);
      }
    } catch (e) {
      this.listError.textContent = `${action} ${id}: ${e.describe ? e.describe() : e.message}`;
    }
    this.refreshList();
  }

  onStudyEvent(event) {
    const id = String(event.study);
    const brief = { state: event.state, runs_done: event.runs_done, runs_total: event.runs_total };
    // A study made elsewhere, or one this page started whose row is not listed yet (a short
    // study can end before the list is fetched again): get its brief.
    if (this.rows.has(id)) this.rows.get(id).update(brief);
    else this.refreshList();
    // The selected study is followed whether or not its row is listed yet: its final event
    // may be the only one it sends.
    if (this.selected?.id === id) {
      const { type, study, ...progress } = event;
      if (this.selected.study) this.applyStudy({ ...this.selected.study, ...progress });
      // The final event: the study object has its summary and finish time. Fetched also
      // when the selected study's first GET is still on its way (its answer may predate
      // this event).
      if (event.state !== 'running') this.refreshSelected();
    }
  }

  onDeleted(id) {
    const row = this.rows.get(id);
    if (row) {
      row.node.remove();
      this.rows.delete(id);
    }
    if (this.selected?.id === id) {
      this.selected = null;
      this.detailNode.hidden = true;
      history.replaceState(null, '', '/?studies');
    }
  }

  async select(id, study) {
    this.selected = { id, study: null, results: null, view: null, resultsAt: 0, resultsTimer: null, resultsDone: -1 };
    history.replaceState(null, '', `/?studies=${encodeURIComponent(id)}`);
    for (const [rowId, row] of this.rows) row.node.classList.toggle('selected', rowId === id);
    this.detailNode.hidden = false;
    this.detailNode.replaceChildren(el('h2', {}, `Study ${id}`), el('p', { class: 'muted' }, 'loading…'));
    if (study) {
      this.applyStudy(study);
      // The study's events may have come over the socket before this page knew its id (a
      // short study can end before the POST's answer is read): ask once it is selected.
      if (study.state === 'running') await this.refreshSelected();
    } else await this.refreshSelected();
    this.refreshList();
  }

  async refreshSelected() {
    const selected = this.selected;
    if (!selected) return;
    try {
      const study = await api.study(selected.id);
      if (this.selected === selected) this.applyStudy(study);
    } catch (e) {
      if (this.selected !== selected) return;
      if (e.status === 404) {
        this.detailNode.replaceChildren(el('h2', {}, `Study ${selected.id}`), el('p', { class: 'error', id: 'study-error' }, 'This study does not exist (deleted, or never made).'));
      } else if (selected.view) setText(selected.view.status, `could not refresh: ${e.message}`);
    }
  }

  // A new state of the selected study (the whole object, or the last one with an event's
  // progress merged in): progress line, and the results when runs landed.
  applyStudy(study) {
    const selected = this.selected;
    if (!selected || String(study.id ?? selected.id) !== selected.id) return;
    // An answer that left the server before the study ended must not bring it back to life.
    if (selected.study && selected.study.state !== 'running' && study.state === 'running') return;
    selected.study = study;
    if (!selected.view) selected.view = this.buildDetail(study);
    const view = selected.view;
    setText(view.state, study.state ?? '');
    view.state.dataset.state = study.state ?? '';
    view.state.title = study.reason ?? '';
    setText(view.progress, progressText(study));
    view.bar.max = Math.max(1, study.runs_total ?? 1);
    view.bar.value = study.runs_done ?? 0;
    view.cancel.disabled = study.state !== 'running';
    this.rows.get(selected.id)?.update({ state: study.state, runs_done: study.runs_done, runs_total: study.runs_total });
    if ((study.runs_done ?? 0) !== selected.resultsDone || (study.state !== 'running' && selected.resultsState !== study.state)) this.scheduleResults();
  }

  // Results at most every RESULTS_EVERY_MS (longer for big studies) while runs land; at
// once when the study ended.
  scheduleResults() {
    const selected = this.selected;
    // One request at a time: the check after it asks again if runs landed meanwhile.
    if (!selected || selected.resultsLoading) return;
    const ended = selected.study.state !== 'running';
    if (selected.resultsTimer) {
      if (!ended) return;
      clearTimeout(selected.resultsTimer); // the study ended: its last rows now
    }
    // A big study's rows take a while to fetch and draw: never spend more than a fifth of
    // the time on them.
    const every = Math.max(RESULTS_EVERY_MS, 5 * (selected.resultsCost ?? 0));
    // After a failed request, even an ended study's rows wait (no tight retry loop).
    const wait = ended && !selected.resultsFailed ? 0 : Math.max(0, selected.resultsAt + every - Date.now());
    selected.resultsTimer = setTimeout(async () => {
      selected.resultsTimer = null;
      selected.resultsLoading = true;
      selected.resultsAt = Date.now();
      const doneBefore = selected.study.runs_done ?? 0;
      const stateBefore = selected.study.state;
      try {
        const results = await api.studyResults(selected.id);
        if (this.selected !== selected) return;
        selected.results = results;
        if (selected.resultsFailed && selected.view) setText(selected.view.status, '');
        selected.resultsFailed = false;
        selected.resultsDone = doneBefore;
        selected.resultsState = stateBefore;
        this.drawResults();
        selected.resultsCost = Date.now() - selected.resultsAt;
      } catch (e) {
        selected.resultsFailed = true;
        if (this.selected === selected && selected.view) setText(selected.view.status, `could not load the results: ${e.message}`);
      } finally {
        selected.resultsLoading = false;
      }
      // Runs that landed while the request was on its way.
      if (this.selected === selected && ((selected.study.runs_done ?? 0) !== selected.resultsDone || selected.study.state !== selected.resultsState)) this.scheduleResults();
    }, wait);
  }

  buildDetail(study) {
    const id = this.selected.id;
    const view = {
      state: el('span', { class: 'state', id: 'study-state' }),
      progress: el('span', { id: 'study-progress' }),
      bar: el('progress', { id: 'study-bar', max: 1, value: 0 }),
      status: el('div', { class: 'error', id: 'study-status' }),
      cancel: el('button', { class: 'secondary', id: 'cancel-study', onclick: () => this.act(id, 'cancel') }, 'cancel'),
      metric: el('select', { name: 'metric', id: 'heatmap-metric' }),
      log: el('input', { type: 'checkbox', name: 'log-scale' }),
      heatmaps: el('div', { class: 'heatmaps', id: 'heatmaps' }),
      legend: el('div', { id: 'heatmap-legend' }),
      divergence: el('div', { id: 'divergence' }),
      boxes: el('div', { class: 'boxplots', id: 'boxplots' }),
      summary: el('div', { id: 'study-summary', class: 'muted' }),
    };
    view.metric.addEventListener('change', () => this.drawResults());
    view.log.addEventListener('change', () => this.drawResults());
    const grid = study.grid ?? [];
    const describeAxis = (a) => `${a.path} ∈ {${a.values.map((v) => (typeof v === 'number' ? formatNumber(v) : JSON.stringify(v))).join(', ')}}`;
    const describeRandom = (r) => `${r.path} ~ ${r.dist}(${Object.entries(r).filter(([k]) => k !== 'path' && k !== 'dist').map(([k, v]) => `${k} ${v}`).join(', ')})`;
    this.detailNode.replaceChildren(
      el('div', { class: 'toolbar' },
        el('h2', { style: 'margin:0' }, `Study ${id}`), view.state,
        el('span', { class: 'spacer' }),
        el('a', { href: api.studyCsvUrl(id), download: `study-${id}.csv`, id: 'study-csv' }, 'download CSV'),
        view.cancel),
      el('div', { class: 'row', style: 'align-items:center' }, view.bar, view.progress),
      view.status,
      el('p', { class: 'muted' },
        `${(study.controllers ?? []).join(', ')} · ${grid.length ? grid.map(describeAxis).join(' × ') : 'no grid'}`,
        (study.random ?? []).length ? ` · ${study.random.map(describeRandom).join(', ')}` : '',
        ` · ${study.samples ?? 1} sample${study.samples === 1 ? '' : 's'} · spec ${study.spec_hash ?? ''}`),
      grid.length ? el('div', {},
        el('h3', {}, 'Heatmap'),
        el('div', { class: 'row', style: 'align-items:center' }, el('label', {}, 'metric (mean over samples)', view.metric),
          el('label', { class: 'check' }, view.log, 'log colour scale'),
          el('span', { class: 'muted' }, 'click a cell: open that run as a live session')),
        view.legend, view.heatmaps) : el('p', { class: 'muted' }, 'No grid: no heatmap.'),
      el('h3', {}, 'Divergence per controller'), view.divergence,
      el('h3', {}, 'RMS error per coordinate and controller'),
      el('p', { class: 'muted' }, 'One point per finished run (box: quartiles, whiskers: 1.5 IQR); click a point to open that run.'),
      view.boxes,
      view.summary);
    return view;
  }

  drawResults() {
    const selected = this.selected;
    if (!selected?.results || !selected.view) return;
    const { study, view } = selected;
    const rows = rowObjects(selected.results);
    selected.rows = rows;
    const columns = selected.results.columns ?? [];
    const metrics = metricColumns(columns);
    if (view.metric.options.length !== metrics.length) {
      const chosen = view.metric.value || 'rms.x';
      view.metric.replaceChildren(...metrics.map((m) => el('option', { value: m, selected: m === chosen }, m)));
    }
    const open = (index) => this.openRun(index);
    if ((study.grid ?? []).length) {
      const metric = view.metric.value || metrics[0];
      const heat = heatmapCells(study, rows, metric);
      const log = view.log.checked && heat.min > 0;
      selected.heat = heat;
      view.legend.replaceChildren(colourLegend(heat.min, heat.max, log, metric));
      view.heatmaps.replaceChildren(...heat.maps.map((map) => el('figure', { class: 'heatmap-figure' },
        el('figcaption', { style: `color:${CONTROLLER_COLOURS[map.controller] ?? 'inherit'}` }, map.controller),
        heatmapCanvas(heat, map, { log, onCell: (cell) => open(cell.runs[0]) }))));
    }
    const divergence = divergenceByController(study, rows);
    view.divergence.replaceChildren(el('table', { class: 'divergence' },
      el('tbody', {}, divergence.map((d) => el('tr', { dataset: { controller: d.controller } },
        el('td', {}, d.controller),
        el('td', { class: 'bar-cell' }, el('span', { class: 'bar', style: `width:${((d.fraction ?? 0) * 100).toFixed(1)}%;background:${CONTROLLER_COLOURS[d.controller] ?? '#444'}` })),
        el('td', { class: 'num fraction' }, d.fraction === null ? '—' : `${(d.fraction * 100).toFixed(1)} %`),
        el('td', { class: 'muted' }, `${d.diverged} of ${d.runs - d.invalid} runs diverged${d.invalid ? `, ${d.invalid} invalid draws` : ''}`))))));
    // One per coordinate of the study's vehicle, in the table's order (rms.x ... rms.<joint>).
    const rmsColumns = columns.filter((c) => c.startsWith('rms.'));
    const boxes = boxPlotData(study, rows, rmsColumns);
    view.boxes.replaceChildren(...rmsColumns.map((column) => boxPlotCanvas(column, boxes[column], { onPoint: (point) => open(point.index), nonNegative: true })));
    const runs = study.summary?.runs ?? rows.length;
    setText(view.summary, `${rows.length} rows loaded${study.summary ? ` · summary over ${runs} runs` : ''}`);
  }

  async openRun(index) {
    const selected = this.selected;
    if (!selected) return;
    setText(selected.view.status, '');
    try {
      const session = await api.openStudyRun(selected.id, index, { mode: 'realtime' });
      location.assign(`/?session=${encodeURIComponent(session.id)}`);
    } catch (e) {
      setText(selected.view.status, `could not open run ${index}: ${e.describe ? e.describe() : e.message}`);
    }
  }
}

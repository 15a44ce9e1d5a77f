// Form parts shared by the sessions, live and compare views: preset and controller
// choices, the gains grid built from the server's gain table, the disturbance editor,
// and showing a server error next to the field it names.

import { el } from './dom.js';
import { COORDINATES } from './channels.js';
import { formatGainValue, gainPatch } from './gains.js';
import { DISTURBANCE_TEMPLATES, appendTemplate, formatDisturbance, parseDisturbanceText } from './disturbance.js';

// GET /api/presets as [{name, description, scenario?}] whatever the container shape.
export function normalisePresets(response) {
  let body = response;
  if (body && !Array.isArray(body) && typeof body === 'object' && body.presets) body = body.presets;
  if (Array.isArray(body)) {
    return body.map((p) => (typeof p === 'string' ? { name: p, description: '' } : withScenario({ name: p.name, description: p.description ?? '' }, p.scenario)));
  }
  return Object.entries(body ?? {}).map(([name, p]) => withScenario({ name, description: typeof p === 'string' ? p : p?.description ?? '' }, p?.scenario));
}

function withScenario(preset, scenario) {
  return scenario ? { ...preset, scenario } : preset;
}

export function presetSelect(presets, selected = 'paper') {
  return el('select', { name: 'preset' }, presets.map((p) => el('option', { value: p.name, selected: p.name === selected, title: p.description }, p.name)));
}

export function controllerSelect(controllers, selected) {
  return el('select', { name: 'controller' }, controllers.map((c) => el('option', { value: c.type, selected: c.type === selected }, c.type)));
}

// The settings of controller.external (GET /api/controllers describes them: values and
// defaults) and the observer switch, for a session whose law runs outside the server.
// read() gives the scenario's controller object; its fields carry the names the server's
// errors use (controller.external.timeout ...).
export function externalControllerEditor(entry) {
  const spec = entry?.external ?? {};
  const choice = (name, fallback) => {
    const values = spec[name]?.values ?? fallback;
    const initial = spec[name]?.default ?? values[0];
    return el('select', { name: `external.${name}` }, values.map((v) => el('option', { value: v, selected: v === initial }, v)));
  };
  const transport = choice('transport', ['websocket', 'dds']);
  const sync = choice('sync', ['lockstep', 'latest']);
  const onTimeout = choice('on_timeout', ['stop', 'hold']);
  const timeout = el('input', { name: 'external.timeout', type: 'number', step: 'any', min: '0', value: String(spec.timeout?.default ?? 5), style: 'width:5rem' });
  const observer = el('input', { type: 'checkbox', name: 'observer.enabled' });
  const node = el('div', { id: 'external-settings' },
    el('h3', {}, 'External controller'),
    el('p', { class: 'muted' }, 'The session waits for your controller: connect it to the controller socket shown on the live view (or run amsim controller).'),
    el('div', { class: 'row' },
      el('label', {}, 'transport', transport),
      el('label', {}, 'sync', sync),
      el('label', {}, 'timeout (s)', timeout),
      el('label', {}, 'on timeout', onTimeout),
      el('label', { style: 'flex-direction:row;gap:.4rem' }, observer, 'disturbance observer on top (u = u_ext − f̂)')));
  return {
    node,
    read() {
      return {
        type: 'external',
        external: { transport: transport.value, sync: sync.value, timeout: Number(timeout.value), on_timeout: onTimeout.value },
        observer: { enabled: observer.checked },
      };
    },
  };
}

// A grid with one input per gain: symbol, name, rule and description from the gain table;
// starts at `values` (falls back to each gain's default). A per-coordinate gain takes one
// number or one per coordinate in `names` (the vehicle's). Returns {node, read(), showErrors()}.
export function gainsGrid(fields, values = {}, names = COORDINATES) {
  const inputs = {};
  const errorNodes = {};
  const node = el('div', { class: 'gains-grid' }, fields.map((field) => {
    const start = values[field.name] ?? field.default;
    const input = el('input', {
      name: `gain-${field.name}`,
      value: formatGainValue(start),
      title: `${field.description}${field.per_coordinate ? ` (one number or ${names.length}: ${names.join(', ')})` : ''}`,
      dataset: { gain: field.name },
    });
    inputs[field.name] = input;
    errorNodes[field.name] = el('span', { class: 'gain-error' });
    return el('label', { class: 'gain', title: field.description },
      el('span', {}, el('span', { class: 'symbol' }, field.symbol), field.symbol === field.name ? '' : ` ${field.name}`),
      input,
      el('small', {}, `default ${formatGainValue(field.default)}${field.rule ? ` · ${field.rule}` : ''}`),
      errorNodes[field.name]);
  }));
  const baseline = Object.fromEntries(fields.map((f) => [f.name, values[f.name] ?? f.default]));

  function showErrors(errors) {
    for (const name of Object.keys(inputs)) {
      const message = errors[name] ?? '';
      inputs[name].classList.toggle('invalid', Boolean(message));
      errorNodes[name].textContent = message;
    }
  }

  return {
    node,
    // {patch, errors}: the changed gains, parse errors by gain name.
    read() {
      const texts = Object.fromEntries(Object.entries(inputs).map(([k, input]) => [k, input.value]));
      const result = gainPatch(fields, texts, baseline, names);
      showErrors(result.errors);
      return result;
    },
    // Everything currently in the form as gain values (for a new session).
    readAll() {
      const texts = Object.fromEntries(Object.entries(inputs).map(([k, input]) => [k, input.value]));
      const result = gainPatch(fields, texts, null, names);
      showErrors(result.errors);
      return result;
    },
    showErrors,
    // After a change was accepted, the form's values become the new baseline.
    acceptValues(patch) {
      Object.assign(baseline, patch);
    },
    inputFor: (name) => inputs[name],
  };
}

// A JSON textarea for disturbance terms with buttons that insert a template term.
export function disturbanceEditor(terms) {
  const textarea = el('textarea', { name: 'disturbance', rows: 5, spellcheck: false });
  textarea.value = formatDisturbance(terms ?? []);
  const buttons = Object.keys(DISTURBANCE_TEMPLATES).map((name) =>
    el('button', {
      type: 'button',
      class: 'secondary',
      onclick: () => { textarea.value = appendTemplate(textarea.value, name); },
    }, name === 'none' ? 'clear' : `+ ${name}`));
  return {
    node: el('div', {}, textarea, el('div', { class: 'row', style: 'gap:.3rem;margin-top:.3rem' }, buttons)),
    textarea,
    read() {
      const parsed = parseDisturbanceText(textarea.value);
      textarea.classList.toggle('invalid', Boolean(parsed.error));
      return parsed;
    },
    set(value) { textarea.value = formatDisturbance(value); },
  };
}

// Gain name named by an error path such as "scenario.controller.gains.k" or "gains.k.3".
export function gainFromErrorPath(path) {
  const match = /(?:^|\.)gains\.([A-Za-z_][A-Za-z0-9_]*)/.exec(path ?? '');
  return match ? match[1] : null;
}

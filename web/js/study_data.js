// The study page's data handling, free of the DOM so node's test runner covers it: the
// grid-values input, the spec the form builds, which form field a server error names,
// study result rows binned into heatmap cells and box plots, and the colour scale.

export const STUDY_CONTROLLERS = ['anftsmc', 'nftsmc', 'smc'];

// Paths people vary most often; the path inputs offer them and accept any other.
export const COMMON_PATHS = [
  'controller.gains.k',
  'controller.gains.c',
  'controller.gains.alpha',
  'uncertainty.M_scale',
  'uncertainty.C_scale',
  'uncertainty.G_scale',
  'disturbance[0].amplitude',
  'disturbance[0].omega',
  'initial.xi[0]',
  'initial.xi[1]',
  'initial.xi[2]',
  'initial.xi[6]',
  'initial.xi[7]',
  'model.links[0].length',
  'model.links[1].length',
];

// The two numbers each distribution takes, in the order the form shows them.
export const DISTRIBUTION_PARAMETERS = {
  uniform: ['low', 'high'],
  loguniform: ['low', 'high'],
  normal: ['mean', 'std'],
};

// `count` evenly spaced values from start to stop, both included.
export function linspace(start, stop, count) {
  if (count === 1) return [start];
  const step = (stop - start) / (count - 1);
  // The last value is `stop` itself, not start + (count-1)*step with its rounding error.
  return Array.from({ length: count }, (_, i) => (i === count - 1 ? stop : start + i * step));
}

// A grid axis's values as typed: "20, 40, 60" or "start:stop:count" ("0.6:1.0:5").
// Returns {values} or {error} (a sentence for the field).
export function parseGridValues(text) {
  const trimmed = String(text ?? '').trim();
  if (trimmed === '') return { error: 'give values: 20, 40, 60 or start:stop:count' };
  if (trimmed.includes(':')) {
    const parts = trimmed.split(':').map((s) => s.trim());
    if (parts.length !== 3) return { error: `"${trimmed}" is not start:stop:count` };
    const [start, stop, count] = parts.map(Number);
    if (parts.some((p) => p === '') || !Number.isFinite(start) || !Number.isFinite(stop)) return { error: `start and stop of "${trimmed}" must be numbers` };
    if (!Number.isInteger(count) || count < 1) return { error: `count of "${trimmed}" must be a whole number ≥ 1` };
    return { values: linspace(start, stop, count) };
  }
  const values = [];
  for (const part of trimmed.split(',')) {
    const item = part.trim();
    const value = Number(item);
    if (item === '' || !Number.isFinite(value)) return { error: `"${item}" is not a number` };
    values.push(value);
  }
  return { values };
}

// A number input's text as a number; '' stays undefined (the server's default applies).
function optionalNumber(text, field, errors) {
  const trimmed = String(text ?? '').trim();
  if (trimmed === '') return undefined;
  const value = Number(trimmed);
  if (!Number.isFinite(value)) errors[field] = `"${trimmed}" is not a number`;
  return value;
}

// The study spec from what the form holds:
//   {preset, duration, controllers: [..], grid: [{path, values}], random: [{path, dist, a, b}],
//    samples, seed}  (texts as typed)
// Returns {spec, errors} where errors maps a form field key (see fieldOfErrorPath) to a
// message; fields left empty are left out so the server's defaults apply.
export function buildStudySpec(form) {
  const errors = {};
  const base = { preset: form.preset };
  const duration = optionalNumber(form.duration, 'duration', errors);
  if (duration !== undefined) base.duration = duration;
  const spec = { base };
  if (!form.controllers || form.controllers.length === 0) errors.controllers = 'choose at least one controller';
  else spec.controllers = [...form.controllers];

  const grid = {};
  (form.grid ?? []).forEach((axis, i) => {
    const path = String(axis.path ?? '').trim();
    if (path === '' && String(axis.values ?? '').trim() === '') return; // an unused axis row
    if (path === '') {
      errors[`grid.${i}.path`] = 'give a path';
      return;
    }
    if (path in grid) {
      errors[`grid.${i}.path`] = `${path} is already an axis`;
      return;
    }
    const parsed = parseGridValues(axis.values);
    if (parsed.error) errors[`grid.${i}.values`] = parsed.error;
    else grid[path] = parsed.values;
  });
  if (Object.keys(grid).length) spec.grid = grid;

  const random = {};
  (form.random ?? []).forEach((axis, i) => {
    const path = String(axis.path ?? '').trim();
    if (path === '') return;
    if (path in random || path in grid) {
      errors[`random.${i}.path`] = `${path} is already varied`;
      return;
    }
    const dist = axis.dist ?? 'uniform';
    const names = DISTRIBUTION_PARAMETERS[dist];
    if (!names) {
      errors[`random.${i}.path`] = `unknown distribution ${dist}`;
      return;
    }
    const entry = { dist };
    [axis.a, axis.b].forEach((text, k) => {
      const value = optionalNumber(text, `random.${i}.${k === 0 ? 'a' : 'b'}`, errors);
      if (value === undefined) errors[`random.${i}.${k === 0 ? 'a' : 'b'}`] = `give ${names[k]}`;
      entry[names[k]] = value;
    });
    random[path] = entry;
  });
  if (Object.keys(random).length) spec.random = random;

  const samples = optionalNumber(form.samples, 'samples', errors);
  if (samples !== undefined) spec.samples = samples;
  const seed = optionalNumber(form.seed, 'seed', errors);
  if (seed !== undefined) spec.seed = seed;
  return { spec, errors };
}

// Which form field a server error path names, given the form's axis paths:
//   "grid.initial.xi[9]" -> "grid.<row>.path" (the row holding that path), "grid.k.2"
//   (a value of it) -> "grid.<row>.values", "random.dt.low" -> "random.<row>.a",
//   "samples", "seed", "controllers.1" -> "controllers", "base.duration" -> "duration",
//   anything else under base -> "preset". '' when nothing in the form matches.
export function fieldOfErrorPath(path, form) {
  const p = String(path ?? '');
  if (p === '') return '';
  if (p === 'samples' || p === 'seed') return p;
  if (p === 'controllers' || p.startsWith('controllers[') || p.startsWith('controllers.')) return 'controllers';
  if (p === 'base.duration' || p === 'duration') return 'duration';
  if (p === 'base' || p.startsWith('base.') || p.startsWith('base[')) return 'preset';
  for (const kind of ['grid', 'random']) {
    if (!p.startsWith(`${kind}.`)) continue;
    const rest = p.slice(kind.length + 1);
    const rows = form?.[kind] ?? [];
    // The longest axis path the error path starts with: "initial.xi[2]" must not claim
    // "initial.xi[20]".
    let best = -1;
    let bestLength = -1;
    rows.forEach((axis, i) => {
      const axisPath = String(axis.path ?? '').trim();
      if (axisPath === '' || !rest.startsWith(axisPath)) return;
      const after = rest.slice(axisPath.length);
      if (after !== '' && !after.startsWith('.') && !after.startsWith('[')) return;
      if (axisPath.length > bestLength) {
        best = i;
        bestLength = axisPath.length;
      }
    });
    if (best < 0) return '';
    const after = rest.slice(bestLength);
    if (kind === 'grid') return after === '' ? `grid.${best}.path` : `grid.${best}.values`;
    const dist = rows[best].dist ?? 'uniform';
    const names = DISTRIBUTION_PARAMETERS[dist] ?? [];
    const name = after.replace(/^\./, '');
    if (name === names[0]) return `random.${best}.a`;
    if (name === names[1]) return `random.${best}.b`;
    return `random.${best}.path`;
  }
  return '';
}

// The JSON results ({columns, rows}) as objects keyed by column name.
export function rowObjects(results) {
  const columns = results?.columns ?? [];
  return (results?.rows ?? []).map((row) => Object.fromEntries(columns.map((name, i) => [name, row[i] ?? null])));
}

// Metric columns worth a colour: every per-coordinate metric group, plus t_end.
export function metricColumns(columns) {
  return (columns ?? []).filter((name) => /^(rms|max_abs|final|peak_u|chattering)\./.test(name) || name === 't_end' || name === 'convergence.worst_error');
}

// Where run `index` sits: controller, grid point and sample, by the numbering of
// docs/studies.md: index = (controller × grid_points + grid_point) × samples + sample.
export function runPlace(index, gridPoints, samples) {
  const sample = index % samples;
  const point = Math.floor(index / samples);
  return { controller: Math.floor(point / gridPoints), gridPoint: point % gridPoints, sample };
}

// The axis indices of a grid point, the first axis varying slowest.
export function gridIndices(gridPoint, sizes) {
  const indices = new Array(sizes.length);
  let rest = gridPoint;
  for (let a = sizes.length - 1; a >= 0; a -= 1) {
    indices[a] = rest % sizes[a];
    rest = Math.floor(rest / sizes[a]);
  }
  return indices;
}

// One heatmap per controller over the study's first two grid axes (a one-axis grid gives
// one row; further axes are averaged over). study: {controllers, grid: [{path, values}],
// samples}. Each cell: {mean (of `metric` over its finished runs with a value, null when
// none), count (rows so far), finished, diverged, invalid, runs (indices, ascending)}.
// Returns {x: axis|null, y: axis|null, maps: [{controller, cells: [row][col]}], min, max}.
export function heatmapCells(study, rows, metric) {
  const axes = study.grid ?? [];
  const sizes = axes.map((a) => a.values.length);
  const gridPoints = sizes.reduce((p, n) => p * n, 1);
  const samples = study.samples ?? 1;
  // Columns along the last of the first two axes, rows along the first (the slow one).
  const xAxis = axes.length >= 2 ? axes[1] : axes[0] ?? null;
  const yAxis = axes.length >= 2 ? axes[0] : null;
  const width = xAxis ? xAxis.values.length : 1;
  const height = yAxis ? yAxis.values.length : 1;
  const maps = study.controllers.map((controller) => ({
    controller,
    cells: Array.from({ length: height }, () => Array.from({ length: width }, () => ({ sum: 0, n: 0, count: 0, finished: 0, diverged: 0, invalid: 0, runs: [] }))),
  }));
  for (const row of rows) {
    const place = runPlace(row.index, gridPoints, samples);
    const map = maps[place.controller];
    if (!map) continue;
    const indices = gridIndices(place.gridPoint, sizes);
    const col = axes.length >= 2 ? indices[1] : axes.length === 1 ? indices[0] : 0;
    const line = axes.length >= 2 ? indices[0] : 0;
    const cell = map.cells[line][col];
    cell.count += 1;
    cell.runs.push(row.index);
    if (row.status === 'diverged') cell.diverged += 1;
    else if (row.status === 'invalid') cell.invalid += 1;
    else cell.finished += 1;
    const value = row[metric];
    if (row.status === 'finished' && typeof value === 'number' && Number.isFinite(value)) {
      cell.sum += value;
      cell.n += 1;
    }
  }
  let min = Infinity;
  let max = -Infinity;
  for (const map of maps) {
    for (const line of map.cells) {
      for (const cell of line) {
        cell.mean = cell.n > 0 ? cell.sum / cell.n : null;
        delete cell.sum;
        delete cell.n;
        cell.runs.sort((a, b) => a - b);
        if (cell.mean !== null) {
          min = Math.min(min, cell.mean);
          max = Math.max(max, cell.mean);
        }
      }
    }
  }
  return { x: xAxis, y: yAxis, maps, min: Number.isFinite(min) ? min : null, max: Number.isFinite(max) ? max : null };
}

// The p-quantile of ascending `sorted` values, interpolating linearly between order
// statistics (numpy's default, as the study summary's p5/p95).
export function quantile(sorted, p) {
  if (sorted.length === 0) return null;
  const pos = p * (sorted.length - 1);
  const lo = Math.floor(pos);
  const hi = Math.min(lo + 1, sorted.length - 1);
  return sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo);
}

// A box plot of `values`: quartiles, Tukey whiskers (the furthest values within 1.5 IQR of
// the box) and the values beyond them. null for no values.
export function boxStats(values) {
  const sorted = values.filter((v) => typeof v === 'number' && Number.isFinite(v)).sort((a, b) => a - b);
  if (sorted.length === 0) return null;
  const q1 = quantile(sorted, 0.25);
  const median = quantile(sorted, 0.5);
  const q3 = quantile(sorted, 0.75);
  const reach = 1.5 * (q3 - q1);
  const inside = sorted.filter((v) => v >= q1 - reach && v <= q3 + reach);
  const low = inside[0];
  const high = inside[inside.length - 1];
  return { count: sorted.length, min: sorted[0], max: sorted[sorted.length - 1], q1, median, q3, low, high, outliers: sorted.filter((v) => v < low || v > high) };
}

// The value axis of a box plot over `values`: their range with 5 % of it added each side
// (one value: 5 % of it, or 1 at zero). A non-negative metric (an RMS) keeps its axis at 0
// or above: the padding never takes it below zero.
export function boxAxisRange(values, { nonNegative = false } = {}) {
  const min = Math.min(...values);
  const max = Math.max(...values);
  let lo = min;
  let hi = max;
  if (lo === hi) {
    const pad = Math.abs(lo) * 0.05 || 1;
    lo -= pad;
    hi += pad;
  }
  const span = hi - lo;
  lo -= span * 0.05;
  hi += span * 0.05;
  if (nonNegative && min >= 0) lo = Math.max(0, lo);
  return { lo, hi };
}

// For box plots: per coordinate column (e.g. "rms.x"), per controller, the finished runs'
// values with their run index: {column: [{controller, points: [{index, value}], box}]}.
export function boxPlotData(study, rows, columns) {
  const out = {};
  for (const column of columns) {
    out[column] = study.controllers.map((controller) => {
      const points = rows
        .filter((r) => r.controller === controller && r.status === 'finished' && typeof r[column] === 'number' && Number.isFinite(r[column]))
        .map((r) => ({ index: r.index, value: r[column] }));
      return { controller, points, box: boxStats(points.map((p) => p.value)) };
    });
  }
  return out;
}

// Per controller: runs so far, how many diverged or were invalid, and the diverged
// fraction of the runs that ran (invalid draws never ran).
export function divergenceByController(study, rows) {
  return study.controllers.map((controller) => {
    const own = rows.filter((r) => r.controller === controller);
    const diverged = own.filter((r) => r.status === 'diverged').length;
    const invalid = own.filter((r) => r.status === 'invalid').length;
    const ran = own.length - invalid;
    return { controller, runs: own.length, diverged, invalid, fraction: ran > 0 ? diverged / ran : null };
  });
}

// Viridis, sampled at nine points; colours between them are interpolated in sRGB.
const VIRIDIS = [
  [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
];

// The colour of t in [0, 1] (clamped) as [r, g, b].
export function colourAt(t) {
  const clamped = Math.min(1, Math.max(0, Number.isFinite(t) ? t : 0));
  const pos = clamped * (VIRIDIS.length - 1);
  const lo = Math.floor(pos);
  const hi = Math.min(lo + 1, VIRIDIS.length - 1);
  const f = pos - lo;
  return VIRIDIS[lo].map((c, k) => Math.round(c + (VIRIDIS[hi][k] - c) * f));
}

// A value's place on the colour scale from min to max; log spacing when `log` (and every
// value is above zero). A constant field sits in the middle.
export function scalePosition(value, min, max, log = false) {
  if (typeof value !== 'number' || !Number.isFinite(value)) return null;
  if (log && min > 0 && value > 0) {
    if (max === min) return 0.5;
    return (Math.log(value) - Math.log(min)) / (Math.log(max) - Math.log(min));
  }
  if (max === min) return 0.5;
  return (value - min) / (max - min);
}

export function cssColour([r, g, b]) {
  return `rgb(${r}, ${g}, ${b})`;
}

// A run's progress as a line: "12 / 40 runs · 3.2 runs/s · 8 s left".
export function progressText(study) {
  const done = study.runs_done ?? 0;
  const total = study.runs_total ?? 0;
  const parts = [`${done} / ${total} runs`];
  if (study.runs_failed) parts.push(`${study.runs_failed} invalid`);
  if (study.state === 'running') {
    if (typeof study.rate === 'number' && Number.isFinite(study.rate)) parts.push(`${study.rate.toFixed(study.rate >= 10 ? 0 : 1)} runs/s`);
    parts.push(typeof study.eta === 'number' && Number.isFinite(study.eta) ? `${formatDuration(study.eta)} left` : 'time left unknown');
  }
  return parts.join(' · ');
}

export function formatDuration(seconds) {
  if (seconds < 60) return `${Math.max(0, Math.round(seconds))} s`;
  if (seconds < 3600) return `${Math.floor(seconds / 60)} min ${Math.round(seconds % 60)} s`;
  return `${Math.floor(seconds / 3600)} h ${Math.round((seconds % 3600) / 60)} min`;
}

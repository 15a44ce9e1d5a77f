import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  boxAxisRange, boxPlotData, boxStats, buildStudySpec, colourAt, divergenceByController, fieldOfErrorPath, gridIndices,
  heatmapCells, linspace, metricColumns, parseGridValues, progressText, quantile, rowObjects, runPlace, scalePosition,
} from '../js/study_data.js';

test('grid values: a comma list or start:stop:count', () => {
  assert.deepEqual(parseGridValues('20, 40,60'), { values: [20, 40, 60] });
  assert.deepEqual(parseGridValues(' 0.6:1.0:5 '), { values: [0.6, 0.7, 0.8, 0.9, 1.0].map((v, i) => (i === 4 ? 1 : 0.6 + i * 0.1)) });
  assert.deepEqual(parseGridValues('3:3:1'), { values: [3] });
  assert.deepEqual(parseGridValues('-1e-2'), { values: [-0.01] });
  assert.match(parseGridValues('').error, /give values/);
  assert.match(parseGridValues('1, x').error, /"x" is not a number/);
  assert.match(parseGridValues('1,,2').error, /"" is not a number/);
  assert.match(parseGridValues('1:2').error, /start:stop:count/);
  assert.match(parseGridValues('1:2:0').error, /count/);
  assert.match(parseGridValues('1:2:2.5').error, /count/);
  assert.match(parseGridValues('a:2:3').error, /must be numbers/);
});

test('linspace ends exactly at stop', () => {
  const v = linspace(0.1, 0.7, 7);
  assert.equal(v.length, 7);
  assert.equal(v[0], 0.1);
  assert.equal(v[6], 0.7);
  assert.ok(Math.abs(v[3] - 0.4) < 1e-15);
});

test('the spec from the form leaves empty fields to the server', () => {
  const { spec, errors } = buildStudySpec({
    preset: 'paper', duration: '0.5', controllers: ['anftsmc', 'smc'],
    grid: [{ path: 'controller.gains.k', values: '20,40' }, { path: '', values: '' }],
    random: [{ path: 'initial.xi[2]', dist: 'normal', a: '0', b: '0.1' }, { path: '', dist: 'uniform', a: '', b: '' }],
    samples: '3', seed: '',
  });
  assert.deepEqual(errors, {});
  assert.deepEqual(spec, {
    base: { preset: 'paper', duration: 0.5 },
    controllers: ['anftsmc', 'smc'],
    grid: { 'controller.gains.k': [20, 40] },
    random: { 'initial.xi[2]': { dist: 'normal', mean: 0, std: 0.1 } },
    samples: 3,
  });
});

test('the form reports its own errors by field', () => {
  const { errors } = buildStudySpec({
    preset: 'paper', duration: 'abc', controllers: [],
    grid: [{ path: 'a.b', values: '1,q' }, { path: '', values: '1' }, { path: 'a.b', values: '2' }],
    random: [{ path: 'r.s', dist: 'uniform', a: '1', b: '' }, { path: 'a.b', dist: 'uniform', a: '1', b: '2' }],
    samples: 'x',
  });
  // grid.0 fails, so grid.2 is the first a.b axis, and random.1 repeats it.
  assert.deepEqual(Object.keys(errors).sort(), ['controllers', 'duration', 'grid.0.values', 'grid.1.path', 'random.0.b', 'random.1.path', 'samples']);
  assert.match(errors['grid.0.values'], /"q"/);
  assert.match(errors['random.0.b'], /give high/);
  assert.match(errors['random.1.path'], /already varied/);
});

test('a server error path names the form field', () => {
  const form = {
    grid: [{ path: 'initial.xi[2]' }, { path: 'initial.xi[20]' }],
    random: [{ path: 'dt', dist: 'uniform' }, { path: 'disturbance[0].amplitude', dist: 'normal' }],
  };
  assert.equal(fieldOfErrorPath('grid.initial.xi[2]', form), 'grid.0.path');
  assert.equal(fieldOfErrorPath('grid.initial.xi[20]', form), 'grid.1.path');
  assert.equal(fieldOfErrorPath('grid.initial.xi[2][1]', form), 'grid.0.values');
  assert.equal(fieldOfErrorPath('grid.initial.xi[2].1', form), 'grid.0.values', 'a value as the server names it');
  assert.equal(fieldOfErrorPath('random.dt.low', form), 'random.0.a');
  assert.equal(fieldOfErrorPath('random.dt.high', form), 'random.0.b');
  assert.equal(fieldOfErrorPath('random.disturbance[0].amplitude.std', form), 'random.1.b');
  assert.equal(fieldOfErrorPath('random.dt', form), 'random.0.path');
  assert.equal(fieldOfErrorPath('random.dt.dist', form), 'random.0.path');
  assert.equal(fieldOfErrorPath('samples', form), 'samples');
  assert.equal(fieldOfErrorPath('seed', form), 'seed');
  assert.equal(fieldOfErrorPath('controllers[1]', form), 'controllers');
  assert.equal(fieldOfErrorPath('controllers.1', form), 'controllers');
  assert.equal(fieldOfErrorPath('base.duration', form), 'duration');
  assert.equal(fieldOfErrorPath('base', form), 'preset');
  assert.equal(fieldOfErrorPath('grid.model.links', form), '');
  assert.equal(fieldOfErrorPath('', form), '');
});

test('rows become objects and metric columns are found', () => {
  const results = { columns: ['index', 'controller', 'k', 'status', 't_end', 'rms.x', 'max_abs.x', 'chattering.q2'], rows: [[0, 'smc', 20, 'finished', 1, 0.5, null, 3]] };
  assert.deepEqual(rowObjects(results), [{ index: 0, controller: 'smc', k: 20, status: 'finished', t_end: 1, 'rms.x': 0.5, 'max_abs.x': null, 'chattering.q2': 3 }]);
  assert.deepEqual(metricColumns(results.columns), ['t_end', 'rms.x', 'max_abs.x', 'chattering.q2']);
});

test('run numbering: controller, grid point, sample; first axis slowest', () => {
  // 2 controllers, 6 grid points (2 x 3), 4 samples.
  assert.deepEqual(runPlace(0, 6, 4), { controller: 0, gridPoint: 0, sample: 0 });
  assert.deepEqual(runPlace(4 * 6 + 4 * 5 + 3, 6, 4), { controller: 1, gridPoint: 5, sample: 3 });
  assert.deepEqual(gridIndices(5, [2, 3]), [1, 2]);
  assert.deepEqual(gridIndices(3, [2, 3]), [1, 0]);
  assert.deepEqual(gridIndices(0, []), []);
});

function fakeStudy() {
  // Axes: a (2 values, slow) x b (3 values); 2 controllers; 2 samples: 24 runs.
  const study = { controllers: ['anftsmc', 'smc'], grid: [{ path: 'a', values: [1, 2] }, { path: 'b', values: [10, 20, 30] }], samples: 2 };
  const rows = [];
  for (let index = 0; index < 24; index += 1) {
    const { controller, gridPoint, sample } = runPlace(index, 6, 2);
    const [ia, ib] = gridIndices(gridPoint, [2, 3]);
    const status = controller === 1 && gridPoint === 5 && sample === 1 ? 'diverged' : 'finished';
    rows.push({ index, controller: study.controllers[controller], a: [1, 2][ia], b: [10, 20, 30][ib], status, 'rms.x': 100 * controller + 10 * ia + ib + sample * 0.5 });
  }
  return { study, rows };
}

test('heatmap cells: mean over samples of finished runs, diverged counted', () => {
  const { study, rows } = fakeStudy();
  const heat = heatmapCells(study, rows.reverse(), 'rms.x');
  assert.equal(heat.x.path, 'b');
  assert.equal(heat.y.path, 'a');
  assert.equal(heat.maps.length, 2);
  assert.equal(heat.maps[0].cells.length, 2);
  assert.equal(heat.maps[0].cells[0].length, 3);
  const c = heat.maps[0].cells[1][2];
  assert.equal(c.mean, 12.25);
  assert.equal(c.count, 2);
  assert.deepEqual(c.runs, [10, 11]);
  const last = heat.maps[1].cells[1][2];
  assert.equal(last.diverged, 1);
  assert.equal(last.finished, 1);
  assert.equal(last.mean, 112, 'only the finished run counts');
  assert.equal(heat.min, 0.25);
  assert.equal(heat.max, 112);
});

test('heatmap of a one-axis grid is one row; of a partial study, empty cells are null', () => {
  const study = { controllers: ['smc'], grid: [{ path: 'k', values: [1, 2, 3] }], samples: 1 };
  const heat = heatmapCells(study, [{ index: 1, controller: 'smc', status: 'finished', 'rms.x': 4 }], 'rms.x');
  assert.equal(heat.y, null);
  assert.equal(heat.maps[0].cells.length, 1);
  assert.deepEqual(heat.maps[0].cells[0].map((c) => c.mean), [null, 4, null]);
  assert.equal(heat.min, 4);
  const none = heatmapCells(study, [], 'rms.x');
  assert.equal(none.min, null);
});

test('quantiles interpolate like numpy', () => {
  assert.equal(quantile([1, 2, 3, 4], 0.5), 2.5);
  assert.equal(quantile([1, 2, 3, 4], 0.25), 1.75);
  assert.equal(quantile([5], 0.95), 5);
  assert.equal(quantile([], 0.5), null);
});

test('box stats: quartiles, Tukey whiskers and outliers', () => {
  const box = boxStats([1, 2, 3, 4, 5, 6, 7, 8, 100, NaN, null]);
  assert.equal(box.count, 9);
  assert.equal(box.median, 5);
  assert.equal(box.q1, 3);
  assert.equal(box.q3, 7);
  assert.equal(box.low, 1);
  assert.equal(box.high, 8);
  assert.deepEqual(box.outliers, [100]);
  assert.equal(boxStats([]), null);
});

test('box plot data per controller keeps each point\'s run', () => {
  const { study, rows } = fakeStudy();
  const data = boxPlotData(study, rows, ['rms.x']);
  assert.equal(data['rms.x'].length, 2);
  assert.equal(data['rms.x'][0].points.length, 12);
  assert.equal(data['rms.x'][1].points.length, 11, 'the diverged run is left out');
  assert.deepEqual(data['rms.x'][0].points[3], { index: 3, value: 1.5 });
  assert.equal(data['rms.x'][1].box.min, 100);
});

test('divergence fraction per controller leaves invalid draws out', () => {
  const study = { controllers: ['anftsmc', 'smc'] };
  const rows = [
    { controller: 'anftsmc', status: 'finished' }, { controller: 'anftsmc', status: 'diverged' },
    { controller: 'anftsmc', status: 'invalid' }, { controller: 'anftsmc', status: 'finished' },
  ];
  assert.deepEqual(divergenceByController(study, rows), [
    { controller: 'anftsmc', runs: 4, diverged: 1, invalid: 1, fraction: 1 / 3 },
    { controller: 'smc', runs: 0, diverged: 0, invalid: 0, fraction: null },
  ]);
});

test('colour scale: viridis ends, clamped, log positions', () => {
  assert.deepEqual(colourAt(0), [68, 1, 84]);
  assert.deepEqual(colourAt(1), [253, 231, 37]);
  assert.deepEqual(colourAt(2), [253, 231, 37]);
  assert.deepEqual(colourAt(-1), [68, 1, 84]);
  assert.deepEqual(colourAt(0.0625), [70, 23, 103]);
  assert.equal(scalePosition(5, 0, 10), 0.5);
  assert.equal(scalePosition(10, 1, 100, true), 0.5);
  assert.equal(scalePosition(3, 3, 3), 0.5);
  assert.equal(scalePosition(null, 0, 1), null);
  assert.equal(scalePosition(-1, -2, 0, true), 0.5, 'log needs positive values: linear then');
});

test('progress line', () => {
  assert.equal(progressText({ state: 'running', runs_done: 12, runs_total: 40, rate: 3.25, eta: 8.4 }), '12 / 40 runs · 3.3 runs/s · 8 s left');
  assert.equal(progressText({ state: 'running', runs_done: 0, runs_total: 40, rate: null, eta: null }), '0 / 40 runs · time left unknown');
  assert.equal(progressText({ state: 'finished', runs_done: 40, runs_total: 40, runs_failed: 2 }), '40 / 40 runs · 2 invalid');
  assert.equal(progressText({ state: 'running', runs_done: 1, runs_total: 9, rate: 12, eta: 125 }), '1 / 9 runs · 12 runs/s · 2 min 5 s left');
});

test('box plot axis: padded 5 % each side, never below 0 for a non-negative metric', () => {
  // An RMS spread from near 0 to 10: the padding alone would start the axis at -0.5.
  const rms = [0.002, 1.3, 4.4, 10.002];
  const free = boxAxisRange(rms);
  assert.ok(free.lo < 0, 'unbounded, the padding goes below the smallest value');
  const axis = boxAxisRange(rms, { nonNegative: true });
  assert.equal(axis.lo, 0);
  assert.equal(axis.hi, free.hi);
  // Values well above 0 keep their padded range; one value gets 5 % of itself, zero gets 1.
  assert.deepEqual(boxAxisRange([10, 20], { nonNegative: true }), { lo: 9.5, hi: 20.5 });
  const one = boxAxisRange([2], { nonNegative: true });
  assert.ok(Math.abs(one.lo - 1.89) < 1e-12 && Math.abs(one.hi - 2.11) < 1e-12, JSON.stringify(one));
  assert.deepEqual(boxAxisRange([0, 0], { nonNegative: true }), { lo: 0, hi: 1.1 });
  // A metric that may be negative (a final error) is padded both ways.
  assert.ok(boxAxisRange([-1, 1]).lo < -1);
  assert.equal(boxAxisRange([-1, 1], { nonNegative: true }).lo, -1.1, 'negative values are shown, not cut');
});

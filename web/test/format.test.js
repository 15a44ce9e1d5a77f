import { test } from 'node:test';
import assert from 'node:assert/strict';
import { controllerHint, controllerLinkText, convergenceStatus, formatLateness, formatNumber, formatSimTime, formatTicks, markedValue, metricsTable, perCoordinate } from '../js/format.js';

test('numbers get four significant digits without trailing zeros', () => {
  assert.equal(formatNumber(1.23456), '1.235');
  assert.equal(formatNumber(2), '2');
  assert.equal(formatNumber(0.5), '0.5');
  assert.equal(formatNumber(-12.5), '-12.5');
  assert.equal(formatNumber(1234.5), '1235');
  assert.equal(formatNumber(0), '0');
});

test('tiny and huge magnitudes use exponents; missing values a dash', () => {
  assert.equal(formatNumber(0.000123456), '1.235e-4');
  assert.equal(formatNumber(3e-7), '3e-7');
  assert.equal(formatNumber(2.5e6), '2.5e+6');
  assert.equal(formatNumber(null), '—');
  assert.equal(formatNumber(NaN), '—');
  assert.equal(formatNumber(undefined), '—');
});

test('times and lateness', () => {
  assert.equal(formatSimTime(1.23456), '1.235 s');
  assert.equal(formatSimTime(undefined), '—');
  assert.equal(formatLateness(0.00042), '0.42 ms');
});

test('per-coordinate metrics from objects or arrays', () => {
  assert.deepEqual(perCoordinate({ x: 1, q2: 8 }), [1, undefined, undefined, undefined, undefined, undefined, undefined, 8]);
  assert.deepEqual(perCoordinate([1, 2, 3, 4, 5, 6, 7, 8]), [1, 2, 3, 4, 5, 6, 7, 8]);
  assert.equal(perCoordinate(undefined).length, 8);
});

test('metrics table keeps the known order and only the rows sent', () => {
  const metrics = {
    peak_u: { x: 10, y: 11, z: 12, phi: 1, theta: 1, psi: 1, q1: 0.1, q2: 0.2 },
    rms: { x: 0.001234, y: 0.5, z: null, phi: 0, theta: 0, psi: 0, q1: 0, q2: 0 },
  };
  const rows = metricsTable(metrics);
  assert.deepEqual(rows.map((r) => r.key), ['rms', 'peak_u']);
  assert.deepEqual(rows[0].cells.slice(0, 3), ['0.001234', '0.5', '—']);
  assert.equal(rows[1].label, 'peak |u|');
  assert.deepEqual(metricsTable(null), []);
});

test('tick labels keep neighbouring ticks apart', () => {
  assert.deepEqual(formatTicks([0, 0.5, 1]), ['0.0', '0.5', '1.0']);
  assert.deepEqual(formatTicks([0, 2, 4]), ['0', '2', '4']);
  assert.deepEqual(formatTicks([5.99998, 5.99999, 6]), ['5.99998', '5.99999', '6.00000']);
  assert.deepEqual(formatTicks([0, 2e5, 4e5]), ['0', '2.00e+5', '4.00e+5']);
  assert.deepEqual(formatTicks([1e-6, 2e-6]), ['1.00e-6', '2.00e-6']);
  assert.deepEqual(formatTicks([3]), ['3']);
});

test('an external controller link reads connected or waiting, round trip and late count', () => {
  assert.equal(controllerLinkText(null), '');
  const link = { transport: 'websocket', sync: 'lockstep', connected: true, waiting: false, late: 2, timeouts: 1,
    round_trip: { p50: 0.00018, p99: 0.0049 } };
  assert.equal(controllerLinkText(link), 'websocket lockstep: connected · round trip 0.18 ms (p99 4.90 ms) · late 2 · timeouts 1');
  assert.match(controllerLinkText({ ...link, connected: false }), /waiting for a controller/);
  assert.match(controllerLinkText({ transport: 'replay', replayed_controls: 5 }), /replayed from its log \(5 controls\)/);
});

test('controllerHint says where a waiting external session takes its controller', () => {
  const loc = { protocol: 'http:', host: '127.0.0.1:8080', origin: 'http://127.0.0.1:8080' };
  const waiting = { id: 'a-1', state: 'running', controller_link: { transport: 'websocket', connected: false } };
  assert.match(controllerHint(waiting, loc), /ws:\/\/127\.0\.0\.1:8080\/api\/sessions\/a-1\/control/);
  assert.match(controllerHint(waiting, { ...loc, protocol: 'https:' }), /^Waiting for a controller: connect it to wss:/);
  assert.match(controllerHint({ ...waiting, controller_link: { transport: 'dds', connected: false } }, loc), /amsim\/control_request/);
  assert.equal(controllerHint({ ...waiting, controller_link: { transport: 'websocket', connected: true } }, loc), '');
  assert.equal(controllerHint({ ...waiting, state: 'finished' }, loc), '');
  assert.equal(controllerHint({ id: 'b', state: 'running', controller_link: null }, loc), '');
  assert.equal(controllerHint({ ...waiting, controller_link: { transport: 'replay' } }, loc), '');
});

// As GET /api/sessions/{id} carries them (server/engine/convergence.cpp).
const notConverged = { converged: false, error_estimate: 0.0234, order: 1.36, relative_change: 0.0199 };
const notAsymptotic = { converged: false, error_estimate: null, order: -1.18, relative_change: 0.2675 };
const converged = { converged: true, error_estimate: 1e-6, order: 1, relative_change: 5e-7 };

test('a value the convergence check finds not converged carries its error estimate and names the check', () => {
  const m = markedValue(0.6991, notConverged);
  assert.equal(m.text, '0.6991 ± 0.023');
  assert.equal(m.unconverged, true);
  assert.match(m.title, /not converged to 1%/);
  assert.match(m.title, /dt\/2 and dt\/4/);
  const n = markedValue(0.001072, notAsymptotic);
  assert.equal(n.text, '0.001072 ± ≥2.9e-4');  // the change at dt/2 when there is no estimate
  assert.match(n.title, /asymptotic range/);
  assert.equal(markedValue(0.0389, converged).text, '0.0389');
  assert.equal(markedValue(0.0389, converged).unconverged, false);
  assert.equal(markedValue(0.0389, undefined).unconverged, false);  // not checked: no mark
});

test('the metrics table marks exactly the checked values that are not converged', () => {
  const metrics = { rms: { x: 0.001072, y: 0.0385, q2: 0.699 }, chattering: { x: 5.2, y: 5.1 } };
  const convergence = { rms: { x: notAsymptotic, y: converged, q2: notConverged } };
  const rows = metricsTable(metrics, convergence);
  const rms = rows.find((r) => r.key === 'rms');
  assert.deepEqual(rms.marks.map((m) => m.unconverged), [true, false, false, false, false, false, false, true]);
  assert.equal(rms.cells[7], '0.699 ± 0.023');
  const chattering = rows.find((r) => r.key === 'chattering');
  assert.ok(chattering.marks.every((m) => !m.unconverged));  // not covered by the check
  assert.ok(metricsTable(metrics).every((r) => r.marks.every((m) => !m.unconverged)));
  assert.ok(metricsTable(metrics, { error: 'cancelled' }).every((r) => r.marks.every((m) => !m.unconverged)));
});

test('a session says whether its metrics were checked for convergence', () => {
  assert.equal(convergenceStatus({ mode: 'realtime' }).state, 'unchecked');
  assert.match(convergenceStatus({ mode: 'realtime' }).text, /Real-time session: its metrics were not checked/);
  assert.equal(convergenceStatus({ mode: 'fast' }).state, 'unchecked');
  assert.equal(convergenceStatus({ mode: 'fast', convergence: null }).state, 'pending');
  assert.equal(convergenceStatus({ mode: 'fast', convergence: { error: 'boom' } }).state, 'failed');
  const checked = convergenceStatus({ mode: 'fast', dt: 1e-4, convergence: { rms: { x: notConverged, y: converged } } });
  assert.equal(checked.state, 'checked');
  assert.match(checked.text, /1 of 2 metric values are not converged/);
  assert.match(checked.text, /6× this run's steps/);
});

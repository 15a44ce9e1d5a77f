import { test } from 'node:test';
import assert from 'node:assert/strict';
import { controllerHint, controllerLinkText, formatLateness, formatNumber, formatSimTime, formatTicks, metricsTable, perCoordinate } from '../js/format.js';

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

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { CHANNEL_COUNT, channelLayout, channelOf } from '../js/channels.js';
import { classifyMessage, storeSample } from '../js/frames.js';
import { ColumnRing } from '../js/ring_buffer.js';
import { PAPER_COORDINATES, coordinateNamesOf, coordinatesOf, vehicleOf, vehicleProblem } from '../js/vehicle.js';
import { parseGainInput, gainPatch } from '../js/gains.js';
import { convergenceStatus, metricsTable, perCoordinate } from '../js/format.js';
import { actuatorLimits } from '../js/saturation.js';
import { samplesToColumns } from '../js/samples.js';

const paper = JSON.parse(readFileSync(new URL('./fixtures/paper_vehicle.json', import.meta.url), 'utf8'));

// A vehicle with a three-joint arm (models/arm3_pyp.urdf's coordinates), bodies in a chain.
function arm3() {
  const v = structuredClone(paper);
  v.coordinates.splice(6, 2, { name: 'shoulder_pitch', unit: 'rad' }, { name: 'wrist_yaw', unit: 'rad' }, { name: 'wrist_pitch', unit: 'rad' });
  v.bodies.push({ ...structuredClone(v.bodies[2]), name: 'forearm', parent: 2, coordinate: 8 });
  return v;
}

test('the layout for 8 coordinates is the one recorded runs were stored in', () => {
  const eight = channelLayout(8);
  assert.equal(eight.channelCount, CHANNEL_COUNT);
  assert.equal(CHANNEL_COUNT, 1 + 8 * 8 + 3);
  for (const field of ['t', 'xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's']) {
    for (let k = 0; k < (field === 't' ? 1 : 8); k++) assert.equal(eight.channelOf(field, k), channelOf(field, k));
  }
  assert.equal(eight.channelOf('xi_ref', 3), 1 + 2 * 8 + 3);
  assert.equal(eight.channelOf('c_hat', 2), 67);
});

test('the layout follows the coordinate count and refuses what no vehicle has', () => {
  const nine = channelLayout(9);
  assert.equal(nine.channelCount, 1 + 8 * 9 + 3);
  assert.equal(nine.channelOf('xi_dot', 0), 10);
  assert.equal(nine.channelOf('s', 8), 1 + 7 * 9 + 8);
  assert.equal(nine.channelOf('c_hat', 0), 73);
  assert.throws(() => nine.channelOf('xi', 9), /xi has no index 9/);
  assert.throws(() => channelLayout(5), /6 to 20 coordinates, not 5/);
  assert.throws(() => channelLayout(21), /not 21/);
  assert.equal(channelLayout(20).channelCount, 1 + 8 * 20 + 3);
});

function frame(t, count) {
  const v = (base) => Array.from({ length: count }, (_, k) => base + k);
  return { type: 'sample', t, xi: v(0), xi_dot: v(100), xi_ref: v(200), e: v(300), u: v(400), f_hat: v(500), f: v(600), s: v(700), c_hat: [1, 2, 3] };
}

test('frames of a 9-coordinate vehicle are checked against 9 and stored in its layout', () => {
  const layout = channelLayout(9);
  assert.equal(classifyMessage(JSON.stringify(frame(1, 9)), layout).kind, 'sample');
  assert.match(classifyMessage(JSON.stringify(frame(1, 8)), layout).reason, /"xi" is not an array of 9/);
  assert.match(classifyMessage(JSON.stringify(frame(1, 9))).reason, /"xi" is not an array of 8/, 'the paper\'s 8 by default');
  const ring = new ColumnRing(layout.channelCount, 4);
  assert.equal(storeSample(ring, frame(0.5, 9), layout), true);
  assert.equal(ring.last(layout.channelOf('xi', 8)), 8);
  assert.equal(ring.last(layout.channelOf('s', 8)), 708);
  assert.equal(ring.last(layout.channelOf('c_hat', 2)), 3);
  const columns = samplesToColumns([frame(0.5, 9)], ['xi'], 9);
  assert.equal(columns.fields.xi.length, 9);
  assert.equal(columns.fields.xi[8][0], 8);
});

test('coordinates come from the session\'s vehicle, else the paper\'s', () => {
  assert.deepEqual(coordinatesOf({}), PAPER_COORDINATES);
  assert.deepEqual(coordinatesOf({ scenario: { preset: 'paper' } }), PAPER_COORDINATES);
  const v = arm3();
  assert.equal(vehicleOf({ vehicle: v }), v);
  assert.equal(vehicleOf({ scenario: { vehicle: v } }), v);
  assert.deepEqual(coordinatesOf({ vehicle: v }).map((c) => c.name),
    ['x', 'y', 'z', 'phi', 'theta', 'psi', 'shoulder_pitch', 'wrist_yaw', 'wrist_pitch']);
  assert.deepEqual(coordinatesOf({ scenario: { vehicle: paper } }), PAPER_COORDINATES);
  assert.equal(vehicleProblem(paper), null);
  assert.equal(vehicleProblem(v), null);
});

test('a malformed description is refused naming the field', () => {
  const cases = [
    [(v) => { v.coordinates = 'x'; }, /vehicle.coordinates is not an array/],
    [(v) => { v.coordinates[7].name = ''; }, /vehicle.coordinates.7.name/],
    [(v) => { v.coordinates[7].name = 'x'; }, /names "x" twice/],
    [(v) => { v.bodies[2].parent = 2; }, /vehicle.bodies.2.parent is not the index of an earlier body/],
    [(v) => { v.bodies[0].joint = 'revolute'; }, /vehicle.bodies.0.joint/],
    [(v) => { v.bodies[1].joint = 'ball'; }, /vehicle.bodies.1.joint/],
    [(v) => { v.bodies[2].coordinate = 6; }, /vehicle.bodies.2.coordinate 6 moves another body/],
    [(v) => { v.bodies[2].coordinate = 8; }, /vehicle.bodies.2.coordinate is not an arm coordinate/],
    [(v) => { v.bodies[1].axis = [0, 0, 0]; }, /vehicle.bodies.1.axis/],
    [(v) => { v.bodies[1].origin.rotation = [1, 0, 0]; }, /vehicle.bodies.1.origin.rotation is not 9 numbers/],
    [(v) => { v.bodies.pop(); }, /move 1 arm coordinates, vehicle.coordinates has 2/],
    [(v) => { v.shapes[1].body = 3; }, /vehicle.shapes.1.body/],
    [(v) => { v.shapes[1].kind = 'mesh'; }, /vehicle.shapes.1.kind/],
    [(v) => { v.shapes[0].size = [1, 0, 1]; }, /vehicle.shapes.0 has no positive size/],
    [(v) => { v.shapes[2].rgba = [1, 0, 0, 2]; }, /vehicle.shapes.2.rgba/],
    [(v) => { v.frames = [{ name: 'tool', body: 1, translation: [0, 0], rotation: [1, 0, 0, 0, 1, 0, 0, 0, 1] }]; }, /vehicle.frames.0.translation/],
  ];
  for (const [spoil, expected] of cases) {
    const v = structuredClone(paper);
    spoil(v);
    assert.match(vehicleProblem(v), expected);
    assert.throws(() => coordinatesOf({ vehicle: v }), expected);
    assert.deepEqual(coordinateNamesOf({ vehicle: v }), PAPER_COORDINATES.map((c) => c.name), 'labels fall back, never throw');
  }
});

test('per-coordinate gains take 1 or 6 + n numbers', () => {
  const names = coordinatesOf({ vehicle: arm3() }).map((c) => c.name);
  assert.deepEqual(parseGainInput('5', true, names), { value: 5 });
  assert.deepEqual(parseGainInput('1 2 3 4 5 6 7 8 9', true, names), { value: [1, 2, 3, 4, 5, 6, 7, 8, 9] });
  assert.match(parseGainInput('1 2 3 4 5 6 7 8', true, names).error, /expects 1 or 9 numbers \(x, .*wrist_pitch\), got 8/);
  const fields = [{ name: 'k', per_coordinate: true }];
  assert.deepEqual(gainPatch(fields, { k: '3' }, { k: new Array(9).fill(3) }, names).patch, {}, 'one number equal to all nine');
  assert.deepEqual(gainPatch(fields, { k: '3' }, { k: new Array(9).fill(2) }, names).patch, { k: 3 });
});

test('metrics, convergence and limits span the vehicle\'s coordinates', () => {
  const names = coordinatesOf({ vehicle: arm3() }).map((c) => c.name);
  assert.deepEqual(perCoordinate({ x: 1, wrist_pitch: 9 }, names), [1, undefined, undefined, undefined, undefined, undefined, undefined, undefined, 9]);
  const rows = metricsTable({ rms: Object.fromEntries(names.map((n, k) => [n, k])) }, null, names);
  assert.equal(rows[0].cells.length, 9);
  assert.equal(rows[0].cells[8], '8');
  const session = {
    vehicle: arm3(),
    dt: 0.001,
    convergence: { rms: Object.fromEntries(names.map((n, k) => [n, { converged: k !== 8 }])) },
  };
  const status = convergenceStatus(session);
  assert.equal(status.total, 9);
  assert.equal(status.bad, 1);
  assert.deepEqual(actuatorLimits({ actuators: { limits: 2 } }, 9), new Array(9).fill(2));
  assert.deepEqual(actuatorLimits({ actuators: { limits: [1, null] } }, 9), [1, ...new Array(8).fill(Infinity)]);
});

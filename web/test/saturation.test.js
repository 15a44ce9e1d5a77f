import { test } from 'node:test';
import assert from 'node:assert/strict';
import { actuatorLimits, hasLimits, saturatedIntervals } from '../js/saturation.js';

test('limits read null, one number or eight values with nulls', () => {
  assert.deepEqual(actuatorLimits({ actuators: { limits: null } }), new Array(8).fill(Infinity));
  assert.deepEqual(actuatorLimits({}), new Array(8).fill(Infinity));
  assert.deepEqual(actuatorLimits({ actuators: { limits: 5 } }), new Array(8).fill(5));
  assert.deepEqual(actuatorLimits({ actuators: { limits: [20, 20, 41, 2.3, 2.3, 0.33, null, 1.5] } }),
    [20, 20, 41, 2.3, 2.3, 0.33, Infinity, 1.5]);
  assert.equal(hasLimits(actuatorLimits({})), false);
  assert.equal(hasLimits(actuatorLimits({ actuators: { limits: 5 } })), true);
});

test('saturated stretches are the runs of samples with some input at its limit', () => {
  const limits = [1, Infinity, 2, Infinity, Infinity, Infinity, Infinity, Infinity];
  const t = [0, 1, 2, 3, 4, 5, 6];
  const u0 = [0, 1, -1, 0.5, 0.2, 0.1, 1];
  const u2 = [0, 0, 0, 0, -2, 0, 0];
  const u1 = [9, 9, 9, 9, 9, 9, 9]; // no limit: never saturated
  const inputs = [u0, u1, u2, [], [], [], [], []];
  assert.deepEqual(saturatedIntervals(t, inputs, limits), [[1, 2], [4, 4], [6, 6]]);
  assert.deepEqual(saturatedIntervals(t, inputs, new Array(8).fill(Infinity)), []);
});

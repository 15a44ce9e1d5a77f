import { test } from 'node:test';
import assert from 'node:assert/strict';
import { formatGainValue, gainPatch, normaliseControllers, parseGainInput } from '../js/gains.js';
import { gainFromErrorPath, normalisePresets } from '../js/forms.js';

const table = [
  { name: 'k', symbol: 'k', description: 'reaching gain', rule: '> 0', per_coordinate: true, default: 50 },
  { name: 'L1', symbol: 'L₁', description: 'adaptation rate', rule: '>= 0', per_coordinate: false, default: 0.001 },
];

test('controller tables in any container shape become one list', () => {
  const fromObject = normaliseControllers({ smc: { gains: table }, nftsmc: table });
  assert.deepEqual(fromObject.map((c) => c.type), ['smc', 'nftsmc']);
  assert.equal(fromObject[0].gains[1].symbol, 'L₁');
  assert.equal(fromObject[1].gains[0].per_coordinate, true);
  const fromArray = normaliseControllers({ controllers: [{ type: 'anftsmc', gains: table }] });
  assert.equal(fromArray[0].type, 'anftsmc');
  assert.equal(fromArray[0].gains.length, 2);
  assert.equal(fromArray[0].gains[0].default, 50);
});

test('gain values show as one number when all coordinates agree', () => {
  assert.equal(formatGainValue([2, 2, 2, 2, 2, 2, 2, 2]), '2');
  assert.equal(formatGainValue([1, 2, 3, 4, 5, 6, 7, 8]), '1, 2, 3, 4, 5, 6, 7, 8');
  assert.equal(formatGainValue(0.001), '0.001');
  assert.equal(formatGainValue(undefined), '');
});

test('parses one number or eight, and explains what is wrong', () => {
  assert.deepEqual(parseGainInput(' 12.5 ', true), { value: 12.5 });
  assert.deepEqual(parseGainInput('1,2 3;4, 5 6 7 8', true), { value: [1, 2, 3, 4, 5, 6, 7, 8] });
  assert.match(parseGainInput('1, 2', true).error, /1 or 8 numbers/);
  assert.match(parseGainInput('abc', true).error, /"abc" is not a number/);
  assert.match(parseGainInput('1 2', false).error, /one number/);
  assert.equal(parseGainInput('', false).error, 'empty');
});

test('the patch holds only changed gains', () => {
  const baseline = { k: 50, L1: 0.001 };
  const unchanged = gainPatch(table, { k: '50', L1: '0.001' }, baseline);
  assert.deepEqual(unchanged, { patch: {}, errors: {} });
  const changed = gainPatch(table, { k: '50, 50, 50, 50, 50, 50, 50, 60', L1: '0.001' }, baseline);
  assert.deepEqual(changed.patch, { k: [50, 50, 50, 50, 50, 50, 50, 60] });
  const sameAsArray = gainPatch(table, { k: '7' }, { k: [7, 7, 7, 7, 7, 7, 7, 7] });
  assert.deepEqual(sameAsArray.patch, {});
  const broken = gainPatch(table, { k: 'x', L1: '2' }, baseline);
  assert.deepEqual(broken.patch, { L1: 2 });
  assert.ok(broken.errors.k);
  const everything = gainPatch(table, { k: '50', L1: '0.001' }, null);
  assert.deepEqual(everything.patch, { k: 50, L1: 0.001 });
});

test('error paths name the gain', () => {
  assert.equal(gainFromErrorPath('scenario.controller.gains.k'), 'k');
  assert.equal(gainFromErrorPath('gains.alpha.3'), 'alpha');
  assert.equal(gainFromErrorPath('scenario.duration'), null);
  assert.equal(gainFromErrorPath(undefined), null);
});

test('presets in any container shape', () => {
  assert.deepEqual(normalisePresets(['paper']), [{ name: 'paper', description: '' }]);
  assert.deepEqual(normalisePresets({ presets: [{ name: 'paper', description: 'd' }] }), [{ name: 'paper', description: 'd' }]);
  assert.deepEqual(normalisePresets({ paper: 'the paper' }), [{ name: 'paper', description: 'the paper' }]);
  const withScenario = normalisePresets({ presets: [{ name: 'paper', description: 'd', scenario: { duration: 10 } }] });
  assert.equal(withScenario[0].scenario.duration, 10);
});

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { decimateColumns, samplesEvery, strideFor } from '../js/decimate.js';

test('stride keeps at most maxPoints', () => {
  assert.equal(strideFor(100, 100), 1);
  assert.equal(strideFor(101, 100), 2);
  assert.equal(strideFor(1000, 100), 10);
  assert.throws(() => strideFor(10, 0), RangeError);
});

test('returns the inputs untouched when they fit', () => {
  const columns = [Float64Array.of(0, 1, 2), Float64Array.of(5, 6, 7)];
  assert.equal(decimateColumns(columns, 10), columns);
});

test('thins all columns alike and always keeps the newest row', () => {
  const n = 10;
  const t = Float64Array.from({ length: n }, (_, i) => i);
  const y = Float64Array.from({ length: n }, (_, i) => 10 * i);
  const [tt, yy] = decimateColumns([t, y], 4);
  assert.deepEqual(Array.from(tt), [0, 3, 6, 9]);
  assert.deepEqual(Array.from(yy), [0, 30, 60, 90]);
  for (const n of [5, 11, 99, 1000, 1001]) {
    const [d] = decimateColumns([Float64Array.from({ length: n }, (_, i) => i)], 7);
    assert.ok(d.length <= 7, `${n} rows thinned to ${d.length}`);
    assert.equal(d[d.length - 1], n - 1);
  }
  const [t2] = decimateColumns([Float64Array.from({ length: 11 }, (_, i) => i)], 4);
  assert.deepEqual(Array.from(t2), [0, 4, 8, 10]);
});

test('reuses scratch storage between calls', () => {
  const scratch = [];
  const column = Float64Array.from({ length: 5000 }, (_, i) => i);
  const first = decimateColumns([column], 500, scratch)[0];
  const second = decimateColumns([column], 500, scratch)[0];
  assert.equal(first.buffer, second.buffer);
  assert.ok(second.length <= 500 && second.length >= 450);
  assert.equal(second[second.length - 1], 4999);
});

test('samplesEvery asks the server for about maxPoints samples', () => {
  assert.equal(samplesEvery(100000, 2000), 50);
  assert.equal(samplesEvery(10, 2000), 1);
  assert.equal(samplesEvery(0, 2000), 1);
});

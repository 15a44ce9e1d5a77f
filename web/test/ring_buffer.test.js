import { test } from 'node:test';
import assert from 'node:assert/strict';
import { ColumnRing } from '../js/ring_buffer.js';

test('holds rows in order until full', () => {
  const ring = new ColumnRing(2, 4);
  for (let i = 0; i < 3; i++) ring.pushRow([i, 10 * i]);
  assert.equal(ring.length, 3);
  assert.deepEqual(Array.from(ring.view(0)), [0, 1, 2]);
  assert.deepEqual(Array.from(ring.view(1)), [0, 10, 20]);
  assert.equal(ring.last(1), 20);
});

test('overwrites the oldest rows and keeps every window contiguous', () => {
  const ring = new ColumnRing(1, 4);
  for (let i = 0; i < 11; i++) ring.pushRow([i]);
  assert.equal(ring.length, 4);
  assert.equal(ring.written, 11);
  assert.deepEqual(Array.from(ring.view(0)), [7, 8, 9, 10]);
  assert.deepEqual(Array.from(ring.view(0, 1, 3)), [8, 9]);
  assert.equal(ring.at(0, 0), 7);
  assert.equal(ring.at(0, 4), undefined);
  // A view is a window on the storage, not a copy.
  assert.equal(ring.view(0).buffer, ring.columns[0].buffer);
});

test('view clamps out-of-range bounds', () => {
  const ring = new ColumnRing(1, 3);
  ring.pushRow([5]);
  assert.deepEqual(Array.from(ring.view(0, -3, 99)), [5]);
  assert.equal(ring.view(0, 2, 1).length, 0);
});

test('lowerBound finds the first row at or after a time, across the wrap', () => {
  const ring = new ColumnRing(1, 5);
  for (let i = 0; i < 8; i++) ring.pushRow([i * 0.5]); // holds 1.5 .. 3.5
  assert.equal(ring.lowerBound(0, 0), 0);
  assert.equal(ring.lowerBound(0, 2.0), 1);
  assert.equal(ring.lowerBound(0, 2.1), 2);
  assert.equal(ring.lowerBound(0, 9), 5);
});

test('clear empties it and rejects nonsense sizes', () => {
  const ring = new ColumnRing(1, 2);
  ring.pushRow([1]);
  ring.clear();
  assert.equal(ring.length, 0);
  assert.equal(ring.last(0), undefined);
  assert.throws(() => new ColumnRing(0, 2), RangeError);
  assert.throws(() => new ColumnRing(1, 1.5), RangeError);
});

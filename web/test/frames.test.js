import { test } from 'node:test';
import assert from 'node:assert/strict';
import { CHANNEL_COUNT, channelOf } from '../js/channels.js';
import { classifyMessage, storeSample } from '../js/frames.js';
import { ColumnRing } from '../js/ring_buffer.js';

function frame(t, scale = 1) {
  const v = (base) => Array.from({ length: 8 }, (_, k) => base + k * scale);
  return { type: 'sample', step: Math.round(t * 1e4), t, xi: v(0), xi_dot: v(100), xi_ref: v(200), e: v(300), u: v(400), f_hat: v(500), f: v(600), s: v(700), c_hat: [1, 2, 3] };
}

test('classifies samples, events and garbage', () => {
  assert.equal(classifyMessage(JSON.stringify(frame(0.1))).kind, 'sample');
  const event = classifyMessage('{"type":"state","state":"paused","t":1.5}');
  assert.equal(event.kind, 'event');
  assert.equal(event.event.state, 'paused');
  assert.deepEqual(classifyMessage('{nope'), { kind: 'invalid', reason: 'not JSON' });
  assert.equal(classifyMessage('[1,2]').kind, 'invalid');
  assert.equal(classifyMessage('{"t":1}').reason, 'no "type"');
});

test('rejects samples with wrong shapes and names the field', () => {
  const short = frame(1);
  short.u = [1, 2, 3];
  assert.match(classifyMessage(JSON.stringify(short)).reason, /"u" is not an array of 8/);
  const noTime = frame(1);
  noTime.t = null;
  assert.match(classifyMessage(JSON.stringify(noTime)).reason, /"t"/);
  const badC = frame(1);
  badC.c_hat = [1];
  assert.match(classifyMessage(JSON.stringify(badC)).reason, /c_hat/);
});

test('stores every field in its channel', () => {
  const ring = new ColumnRing(CHANNEL_COUNT, 8);
  assert.equal(storeSample(ring, frame(0.25)), true);
  assert.equal(ring.last(channelOf('t')), 0.25);
  assert.equal(ring.last(channelOf('xi', 0)), 0);
  assert.equal(ring.last(channelOf('xi', 7)), 7);
  assert.equal(ring.last(channelOf('xi_ref', 3)), 203);
  assert.equal(ring.last(channelOf('f_hat', 6)), 506);
  assert.equal(ring.last(channelOf('s', 7)), 707);
  assert.equal(ring.last(channelOf('c_hat', 2)), 3);
});

test('skips frames that do not advance time and stores null as NaN', () => {
  const ring = new ColumnRing(CHANNEL_COUNT, 8);
  storeSample(ring, frame(1));
  assert.equal(storeSample(ring, frame(1)), false);
  assert.equal(storeSample(ring, frame(0.5)), false);
  const withNull = frame(2);
  withNull.e[4] = null;
  assert.equal(storeSample(ring, withNull), true);
  assert.equal(ring.length, 2);
  assert.ok(Number.isNaN(ring.last(channelOf('e', 4))));
});

test('channel numbers are distinct and cover the frame', () => {
  const fields = ['xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's'];
  const all = new Set([channelOf('t'), ...fields.flatMap((f) => [0, 1, 2, 3, 4, 5, 6, 7].map((k) => channelOf(f, k))), 0, 1, 2].map(String));
  const channels = new Set([channelOf('t'), ...fields.flatMap((f) => [0, 1, 2, 3, 4, 5, 6, 7].map((k) => channelOf(f, k))), ...[0, 1, 2].map((k) => channelOf('c_hat', k))]);
  assert.equal(channels.size, CHANNEL_COUNT);
  assert.ok(all.size > 0);
  assert.throws(() => channelOf('xi', 8), RangeError);
  assert.throws(() => channelOf('bogus', 0), RangeError);
});

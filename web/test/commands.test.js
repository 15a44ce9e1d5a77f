import { test } from 'node:test';
import assert from 'node:assert/strict';
import { CommandFeed, appliedTime, marksPlots } from '../js/commands.js';

// As docs/api.md shows them.
const entry = { seq: 1, kind: 'gains', status: 'queued', requested_t: 0.212, t: 0.213, step: 213, patch: { c: 15 }, gains: { c: 15, eps: 10, kappa: 20 } };

test('a PATCH reply takes effect at its command entry\'s t, not at requested_t', () => {
  assert.equal(appliedTime({ id: '3fa2c1-4', command: entry }), 0.213);
});

test('a command log entry on its own gives its t', () => {
  assert.equal(appliedTime(entry), 0.213);
  assert.equal(appliedTime({ seq: 2, kind: 'pause', status: 'applied', requested_t: 1.2, t: 1.2, step: 1200 }), 1.2);
});

test('a stream event carrying a command gives the nested command\'s t', () => {
  const event = { type: 'command', session: '3fa2c1-4', command: { ...entry, status: 'applied' } };
  assert.equal(appliedTime(event), 0.213);
  // A wrapper's own time is not when the command applied.
  assert.equal(appliedTime({ type: 'state', t: 9, command: { ...entry, t: 0.5 } }), 0.5);
});

test('field names the server never sends are not read', () => {
  assert.equal(appliedTime({ applied_t: 1.5 }), undefined);
  assert.equal(appliedTime({ applied_at: 1.5, t_applied: 1.5 }), undefined);
  assert.equal(appliedTime({ id: 'x', command: { applied_t: 1.5 } }), undefined);
  assert.equal(appliedTime({ requested_t: 1.5 }), undefined);
});

test('anything without a numeric t gives undefined', () => {
  for (const message of [undefined, null, 3, 'text', {}, { t: null }, { t: '0.2' }, { command: null }]) {
    assert.equal(appliedTime(message), undefined, JSON.stringify(message));
  }
});

test('gain and disturbance changes are drawn on the plots, run controls are not', () => {
  assert.equal(marksPlots({ kind: 'gains' }), true);
  assert.equal(marksPlots({ kind: 'disturbance' }), true);
  for (const kind of ['pause', 'resume', 'stop']) assert.equal(marksPlots({ kind }), false, kind);
  assert.equal(marksPlots(undefined), false);
});

test('the command feed keeps reported entries by seq and tells its listeners until they leave', () => {
  const feed = new CommandFeed();
  const heard = [];
  const unsubscribe = feed.subscribe((c) => heard.push(c.seq));
  feed.report({ ...entry, status: 'applied' });
  assert.equal(feed.reportedEntry(1).status, 'applied');
  assert.equal(feed.reportedEntry(2), undefined);
  unsubscribe();
  feed.report({ ...entry, seq: 2 });
  assert.deepEqual(heard, [1]);
  assert.equal(feed.reportedEntry(2).seq, 2);
});

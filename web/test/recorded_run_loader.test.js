import { test } from 'node:test';
import assert from 'node:assert/strict';
import { CHANNEL_COUNT, channelOf } from '../js/channels.js';
import { ColumnRing } from '../js/ring_buffer.js';
import { loadRecordedRun } from '../js/recorded_run_loader.js';

// No page here: no header badge to update, and the server's answers come from `replies`.
globalThis.document = { getElementById: () => null };
let requested = [];
let replies = {};
globalThis.fetch = async (url) => {
  requested.push(url);
  const path = url.split('?')[0];
  const body = replies[path];
  return { ok: body !== undefined, status: body !== undefined ? 200 : 404, text: async () => (body !== undefined ? JSON.stringify(body) : '') };
};

function frame(t) {
  const v = () => [0, 1, 2, 3, 4, 5, 6, 7];
  return { type: 'sample', t, xi: v(), xi_dot: v(), xi_ref: v(), e: v(), u: v(), f_hat: v(), f: v(), s: v(), c_hat: [1, 2, 3] };
}

function recordingView() {
  const calls = [];
  const view = { calls };
  for (const name of ['log', 'samplesArrived', 'traceRecorded', 'showMetrics', 'showNoMetrics', 'showReadOnly', 'markApplied']) {
    view[name] = (...args) => calls.push([name, ...args]);
  }
  return view;
}

const archived = { id: 'r1', archived: true, state: 'finished', metrics: { rms: [1] }, archive: { state: 'complete', samples_stored: 3, every_steps: 10 } };

test('an archived run turns the page read only, then loads its samples and command log once', async () => {
  requested = [];
  replies = {
    '/api/sessions/r1/samples': { samples: [frame(0), frame(0.1), { type: 'sample', t: 'bad' }, frame(0.2)] },
    '/api/sessions/r1/commands': { session: 'r1', commands: [
      { seq: 1, kind: 'gains', status: 'applied', requested_t: 0.05, t: 0.06, step: 60 },
      { seq: 2, kind: 'stop', status: 'applied', t: 0.2, step: 200 },
    ] },
  };
  const ring = new ColumnRing(CHANNEL_COUNT, 16);
  const view = recordingView();
  await loadRecordedRun({ id: 'r1', session: archived, ring, view });
  assert.equal(ring.length, 3);
  assert.equal(ring.last(channelOf('t')), 0.2);
  assert.deepEqual(requested, ['/api/sessions/r1/samples?source=archive&every=1&format=json', '/api/sessions/r1/commands']);
  assert.deepEqual(view.calls, [
    ['showReadOnly', archived],
    ['showMetrics', { rms: [1] }],
    ['samplesArrived'],
    ['traceRecorded'],
    ['log', 'loaded 3 recorded samples'],
    ['markApplied', 0.06, 'gains'],
    ['log', 'gains #1 applied at t = 0.06'],
    ['log', 'stop #2 applied at t = 0.2'],
  ]);
});

test('an interrupted run says why it has no metrics, and a failed load is logged', async () => {
  replies = {};
  const view = recordingView();
  await loadRecordedRun({ id: 'r2', session: { id: 'r2', archived: true, state: 'interrupted' }, ring: new ColumnRing(CHANNEL_COUNT, 4), view });
  const names = view.calls.map(([name]) => name);
  assert.deepEqual(names, ['showReadOnly', 'showNoMetrics', 'log', 'log']);
  assert.equal(view.calls[1][1], 'no metrics: the run was interrupted before it could compute them');
  assert.match(view.calls[2][1], /^samples unavailable: HTTP 404/);
  assert.match(view.calls[3][1], /^command log unavailable: HTTP 404/);
});

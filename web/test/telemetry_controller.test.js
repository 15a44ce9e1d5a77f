import { test } from 'node:test';
import assert from 'node:assert/strict';
import { CHANNEL_COUNT, channelOf } from '../js/channels.js';
import { CommandFeed } from '../js/commands.js';
import { ColumnRing } from '../js/ring_buffer.js';
import { TelemetryController } from '../js/telemetry_controller.js';

// The stream's address is built from the page's; nothing is opened in these tests.
globalThis.location = { protocol: 'http:', host: '127.0.0.1:8080' };

function frame(t) {
  const v = () => [0, 1, 2, 3, 4, 5, 6, 7];
  return { type: 'sample', t, xi: v(), xi_dot: v(), xi_ref: v(), e: v(), u: v(), f_hat: v(), f: v(), s: v(), c_hat: [1, 2, 3] };
}

// A view that records every hook call.
function recordingView() {
  const calls = [];
  const record = (name) => (...args) => calls.push([name, ...args]);
  const view = { calls };
  for (const name of ['log', 'samplesArrived', 'showLostFrames', 'showStateBadge', 'showState', 'showMetrics', 'showReadOnly', 'markApplied', 'switchToArchived']) view[name] = record(name);
  return view;
}

function controller(requestedHz) {
  const view = recordingView();
  const commands = new CommandFeed();
  const ring = new ColumnRing(CHANNEL_COUNT, 8);
  const telemetry = new TelemetryController({ id: 's1', session: { state: 'running', stream_hz: 20 }, ring, requestedHz, view, commands });
  return { telemetry, view, commands, ring };
}

test('streams at ?hz= when given, else at the session\'s rate', () => {
  assert.equal(controller('60').telemetry.hz, 60);
  assert.equal(controller(null).telemetry.hz, 20);
  assert.match(controller('60').telemetry.stream.url, /^ws:\/\/127\.0\.0\.1:8080\/api\/sessions\/s1\/stream\?hz=60$/);
});

test('samples go into the ring, duplicates and garbage do not', () => {
  const { telemetry, view, ring } = controller();
  telemetry.receive(JSON.stringify(frame(0.1)));
  telemetry.receive(JSON.stringify(frame(0.1)));
  telemetry.receive('{nope');
  assert.equal(ring.length, 1);
  assert.equal(ring.last(channelOf('t')), 0.1);
  assert.deepEqual(view.calls, [['samplesArrived'], ['log', 'ignored a message: not JSON']]);
});

test('the lost count is the server\'s running total', () => {
  const { telemetry, view } = controller();
  telemetry.receive('{"type":"lost","lost":3}');
  telemetry.receive('{"type":"lost","lost":"?"}');
  assert.equal(telemetry.lostFrames, 3);
  assert.deepEqual(view.calls, [['showLostFrames', 3], ['showLostFrames', 3]]);
});

test('a state event sets the badge, is logged and carries its metrics', () => {
  const { telemetry, view } = controller();
  telemetry.receive(JSON.stringify({ type: 'state', state: 'paused', t: 1.5, metrics: { rms: [1] } }));
  assert.deepEqual(view.calls, [['showStateBadge', 'paused'], ['log', 'state → paused at t = 1.5'], ['showMetrics', { rms: [1] }]]);
});

test('an applied command is marked at its t, reported to the feed and logged', () => {
  const { telemetry, view, commands } = controller();
  const heard = [];
  commands.subscribe((c) => heard.push(c));
  const command = { seq: 4, kind: 'gains', status: 'applied', requested_t: 0.212, t: 0.213, step: 213 };
  telemetry.receive(JSON.stringify({ type: 'command', session: 's1', command }));
  telemetry.receive(JSON.stringify({ type: 'command', session: 's1', command: { seq: 5, kind: 'pause', status: 'applied', t: 0.5 } }));
  assert.deepEqual(view.calls, [['markApplied', 0.213, 'gains'], ['log', 'gains #4 applied at t = 0.213'], ['log', 'pause #5 applied at t = 0.5']]);
  assert.deepEqual(heard.map((c) => c.seq), [4, 5]);
  assert.equal(commands.reportedEntry(4).t, 0.213);
});

test('other events are logged with their message', () => {
  const { telemetry, view } = controller();
  telemetry.receive('{"type":"deleted","session":"s1"}');
  telemetry.receive('{"type":"error","message":"session vanished"}');
  assert.deepEqual(view.calls, [['log', 'deleted'], ['log', 'error: session vanished']]);
});

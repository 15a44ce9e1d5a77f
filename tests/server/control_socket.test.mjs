// /api/ws: every operation as {"op", "id", ...} with replies echoing the id; subscriptions
// to several sessions on one socket at chosen rates.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, api, openSocket, waitFor } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => { await server.stop(); });

const scenario = { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: null };

test('start, get, list, set_gains, set_disturbance, pause, resume, stop, commands, delete', async () => {
  const sock = await openSocket(server, '/api/ws');
  const started = await sock.request('start', { scenario, stream_hz: 20 });
  assert.equal(started.type, 'reply');
  assert.equal(started.op, 'start');
  const id = started.result.id;
  assert.equal(started.result.state, 'running');

  const got = await sock.request('get', { session: id });
  assert.equal(got.result.id, id);
  const listed = await sock.request('list');
  assert.ok(listed.result.sessions.some((s) => s.id === id));

  const g = Object.keys(started.result.gains).find((k) => typeof started.result.gains[k] === 'number');
  const gains = await sock.request('set_gains', { session: id, gains: { [g]: started.result.gains[g] * 2 } });
  assert.equal(gains.result.command.kind, 'gains');
  assert.equal(typeof gains.result.command.t, 'number');
  const bad = await sock.request('set_gains', { session: id, gains: { [g]: -1 } });
  assert.equal(bad.type, 'error');
  assert.match(bad.error.path, new RegExp(g));

  const dist = await sock.request('set_disturbance', { session: id, disturbance: [{ type: 'constant', amplitude: 0.5 }] });
  assert.equal(dist.result.command.kind, 'disturbance');

  assert.equal((await sock.request('pause', { session: id })).result.state, 'paused');
  assert.equal((await sock.request('resume', { session: id })).result.state, 'running');
  assert.equal((await sock.request('stop', { session: id })).result.state, 'stopped');
  const log = await sock.request('commands', { session: id });
  assert.deepEqual(log.result.commands.map((c) => c.kind), ['gains', 'disturbance', 'pause', 'resume', 'stop']);
  assert.equal(log.result.commands[0].status, 'applied');
  const stats = await sock.request('stats');
  assert.equal(typeof stats.result.frames_sent, 'number');
  assert.equal((await sock.request('delete', { session: id })).result.deleted, true);
  assert.equal((await sock.request('get', { session: id })).error.code, 'unknown_session');
  await sock.close();
});

test('subscribe to two sessions at different rates on one socket, then unsubscribe', async () => {
  const sock = await openSocket(server, '/api/ws');
  const a = (await sock.request('start', { scenario })).result.id;
  const b = (await sock.request('start', { scenario, subscribe: 10 })).result.id;
  const sub = await sock.request('subscribe', { session: a, hz: 50 });
  assert.equal(sub.result.subscribed, true);
  const framesOf = (id) => sock.messages.filter((m) => m.type === 'sample' && m.session === id);
  await waitFor(() => framesOf(a).length >= 25 && framesOf(b).length >= 5, 5000, 'frames from both sessions');
  const fa = framesOf(a);
  const fb = framesOf(b);
  for (let i = 1; i < fa.length; i++) assert.ok(Math.abs(fa[i].t - fa[i - 1].t - 0.02) < 1e-9);
  for (let i = 1; i < fb.length; i++) assert.ok(Math.abs(fb[i].t - fb[i - 1].t - 0.1) < 1e-9);

  assert.equal((await sock.request('unsubscribe', { session: a })).result.subscribed, false);
  await new Promise((r) => setTimeout(r, 100));
  const count = framesOf(a).length;
  await new Promise((r) => setTimeout(r, 300));
  assert.equal(framesOf(a).length, count, 'no frames after unsubscribe');
  assert.ok(framesOf(b).length > fb.length, 'the other subscription goes on');

  // Events arrive on the socket too: stopping b sends its state change.
  await api(server, 'POST', `/api/sessions/${b}/stop`);
  const ev = await sock.next((m) => m.type === 'state' && m.session === b && m.state === 'stopped');
  assert.ok(ev.metrics && ev.metrics.rms, 'the final event carries the metrics');
  await sock.close();
});

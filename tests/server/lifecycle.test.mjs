// The session lifecycle over HTTP against the real server: create, inspect, pause, resume,
// stop, delete; presets, schema, controllers, stats, samples (JSON and CSV), commands.
import { test, before, after } from 'node:test';
import Ajv2020 from 'ajv/dist/2020.js';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServer, api, createSession, waitForState, waitFor, paperShort, rawRequest } from './harness.mjs';

let server;
let webRoot;
before(async () => {
  // A web root of our own, with a file beside it that must stay unreachable.
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-web-'));
  webRoot = path.join(dir, 'web');
  fs.mkdirSync(path.join(webRoot, 'js'), { recursive: true });
  fs.writeFileSync(path.join(webRoot, 'index.html'), '<!doctype html><title>amsim</title>');
  fs.writeFileSync(path.join(webRoot, 'js', 'app.js'), 'export const x = 1;');
  fs.writeFileSync(path.join(webRoot, 'style.css'), 'body{}');
  fs.writeFileSync(path.join(dir, 'secret.txt'), 'SECRET-OUTSIDE-ROOT');
  server = await startServer(['--web-root', webRoot]);
});
after(async () => {
  await server.stop();
  fs.rmSync(path.dirname(webRoot), { recursive: true, force: true });
});

test('health, presets, schema and controllers', async () => {
  const health = await api(server, 'GET', '/api/health');
  assert.equal(health.status, 200);
  assert.equal(health.body.status, 'ok');

  const presets = await api(server, 'GET', '/api/presets');
  assert.equal(presets.status, 200);
  const names = presets.body.presets.map((p) => p.name);
  assert.ok(names.includes('paper'), `presets: ${names}`);
  for (const p of presets.body.presets) {
    assert.equal(typeof p.description, 'string');
    assert.equal(typeof p.scenario.dt, 'number');
  }

  const schema = await api(server, 'GET', '/api/schema');
  assert.equal(schema.status, 200);
  assert.equal(schema.body.type, 'object');
  assert.ok(schema.body.properties.controller, 'schema describes controller');

  const controllers = await api(server, 'GET', '/api/controllers');
  assert.equal(controllers.status, 200);
  assert.ok(JSON.stringify(controllers.body).includes('smc'));

  // The schema takes every vehicle's scenarios: the shipped model files, and per-coordinate
  // fields of 9 values or keyed by a URDF's joint names; and still refuses what the reader does.
  const validate = new Ajv2020({ strict: false }).compile(schema.body);
  const models = new URL('../../models/', import.meta.url);
  for (const file of ['paper_urdf.json', 'arm3_pyp.json', 'dual_arm.json']) {
    const doc = JSON.parse(fs.readFileSync(new URL(file, models), 'utf8'));
    assert.ok(validate(doc), `${file}: ${JSON.stringify(validate.errors)}`);
  }
  const arm = { model: { urdf_text: fs.readFileSync(new URL('arm3_pyp.urdf', models), 'utf8') },
    initial: { xi: [0, 0, 0, 0, 0, 0, 0.1, 0.2, 0.3] }, reference: { wrist_yaw: 0.4 },
    actuators: { limits: { shoulder_pitch: 2 } } };
  assert.ok(validate(arm), JSON.stringify(validate.errors));
  assert.equal((await api(server, 'POST', '/api/sessions', { scenario: { ...arm, duration: 0.05 }, mode: 'fast' })).status, 201);
  assert.equal(validate({ initial: { xi: [0, 0, 0] } }), false, 'three values are no vehicle');
});

test('full lifecycle: running -> paused -> running -> stopped -> deleted', async () => {
  const created = await createSession(server, { scenario: paperShort({ controller: { type: 'smc' }, duration: null }), rate: 1 });
  assert.match(created.id, /\S+/);
  assert.equal(created.state, 'running');
  assert.equal(created.mode, 'realtime');
  assert.equal(created.controller, 'smc');
  assert.equal(created.duration, null);
  for (const key of ['rms', 'max_abs', 'final', 'chattering', 'peak_u']) assert.ok(key in created.metrics, key);
  assert.ok(created.scenario && created.gains && Array.isArray(created.disturbance));

  const list = await api(server, 'GET', '/api/sessions');
  assert.ok(list.body.sessions.some((s) => s.id === created.id));

  // Time advances in real time.
  const later = await waitFor(async () => {
    const r = await api(server, 'GET', `/api/sessions/${created.id}`);
    return r.body.t > 0.2 ? r.body : null;
  }, 5000, 'sim time to pass 0.2 s');
  assert.ok(later.steps >= 200);
  assert.ok(later.lateness && typeof later.lateness.p99 === 'number');

  const paused = await api(server, 'POST', `/api/sessions/${created.id}/pause`);
  assert.equal(paused.status, 200);
  assert.equal(paused.body.state, 'paused');
  const t1 = (await api(server, 'GET', `/api/sessions/${created.id}`)).body.t;
  await new Promise((r) => setTimeout(r, 200));
  const t2 = (await api(server, 'GET', `/api/sessions/${created.id}`)).body.t;
  assert.equal(t2, t1, 'sim time holds while paused');

  const again = await api(server, 'POST', `/api/sessions/${created.id}/pause`);
  assert.equal(again.status, 409);

  const resumed = await api(server, 'POST', `/api/sessions/${created.id}/resume`);
  assert.equal(resumed.body.state, 'running');
  await waitFor(async () => (await api(server, 'GET', `/api/sessions/${created.id}`)).body.t > t2 + 0.05, 5000, 'time to advance after resume');

  const stopped = await api(server, 'POST', `/api/sessions/${created.id}/stop`);
  assert.equal(stopped.body.state, 'stopped');
  const afterStop = await api(server, 'PATCH', `/api/sessions/${created.id}/gains`, { k: 5 });
  assert.equal(afterStop.status, 409);

  const log = await api(server, 'GET', `/api/sessions/${created.id}/commands`);
  assert.deepEqual(log.body.commands.map((c) => c.kind), ['pause', 'resume', 'stop']);
  for (const c of log.body.commands) assert.equal(c.status, 'applied');

  const del = await api(server, 'DELETE', `/api/sessions/${created.id}`);
  assert.equal(del.status, 200);
  assert.equal((await api(server, 'GET', `/api/sessions/${created.id}`)).status, 404);
});

test('a session with a duration finishes; samples as JSON and CSV', async () => {
  const s = await createSession(server, { scenario: paperShort({ controller: { type: 'smc' }, duration: 0.5 }), mode: 'fast', history_hz: 100 });
  const done = await waitForState(server, s.id, 'finished');
  assert.equal(done.steps, 500);
  assert.ok(Math.abs(done.t - 0.5) < 1e-12);

  const all = await api(server, 'GET', `/api/sessions/${s.id}/samples`);
  assert.equal(all.status, 200);
  assert.equal(all.body.count, 51, 'sample 0 plus one per 10 ms');
  const ts = all.body.samples.map((x) => x.t);
  for (let i = 1; i < ts.length; i++) assert.ok(ts[i] > ts[i - 1]);
  for (const k of ['xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's', 'c_hat']) assert.ok(Array.isArray(all.body.samples[3][k]), k);

  const part = await api(server, 'GET', `/api/sessions/${s.id}/samples?from=0.1&to=0.2&every=2`);
  assert.deepEqual(part.body.samples.map((x) => Math.round(x.t * 1000)), [100, 120, 140, 160, 180, 200]);

  const csv = await api(server, 'GET', `/api/sessions/${s.id}/samples?format=csv&to=0.05`);
  assert.equal(csv.status, 200);
  assert.match(csv.headers.get('content-type'), /text\/csv/);
  const lines = csv.body.trim().split('\n');
  assert.equal(lines.length, 1 + 6);
  assert.ok(lines[0].split(',').length > 20, 'CSV header names the columns');
});

test('stats report sessions by state, steps and telemetry counters', async () => {
  const stats = await api(server, 'GET', '/api/stats');
  assert.equal(stats.status, 200);
  for (const k of ['running', 'paused', 'finished', 'stopped', 'diverged', 'failed'])
    assert.equal(typeof stats.body.sessions.by_state[k], 'number');
  assert.ok(stats.body.steps_total > 0);
  for (const k of ['p50', 'p99', 'max']) assert.equal(typeof stats.body.lateness[k], 'number');
  for (const k of ['clients', 'frames_sent', 'frames_dropped', 'steps_per_second']) assert.equal(typeof stats.body[k], 'number');
});

test('the dashboard files: index at /, MIME types, no traversal', async () => {
  const index = await fetch(server.base + '/');
  assert.equal(index.status, 200);
  assert.match(index.headers.get('content-type'), /text\/html/);
  assert.match(await index.text(), /<title>amsim/);
  const deep = await fetch(server.base + '/?session=abc');
  assert.equal(deep.status, 200);
  const js = await fetch(server.base + '/js/app.js');
  assert.equal(js.status, 200);
  assert.match(js.headers.get('content-type'), /text\/javascript/);
  const css = await fetch(server.base + '/style.css');
  assert.match(css.headers.get('content-type'), /text\/css/);
  for (const evil of ['/../secret.txt', '/%2e%2e/secret.txt', '/..%2fsecret.txt', '/js/../../secret.txt', '/js/%2e%2e/%2e%2e/secret.txt', '/%252e%252e/secret.txt']) {
    const r = await rawRequest(server, `GET ${evil} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n`);
    assert.ok(r.status === 404 || r.status === 400, `${evil} -> ${r.status}`);
    assert.ok(!r.text.includes('SECRET-OUTSIDE-ROOT'), `${evil} leaked a file outside the web root`);
  }
  const missing = await fetch(server.base + '/no-such-file.js');
  assert.equal(missing.status, 404);
});

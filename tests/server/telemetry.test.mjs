// Telemetry over /api/sessions/{id}/stream: frame shape, rate, live gain changes applied at
// the reported time (and replayed from the command log), and slow clients.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { startServer, api, createSession, openSocket, waitFor, waitForState } from './harness.mjs';

let server;
before(async () => { server = await startServer(['--stall-timeout', '3', '--client-queue', '256']); });
after(async () => { await server.stop(); });

const scenario = { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: null };
const samplesOf = (sock) => sock.messages.filter((m) => m.type === 'sample');

// Every replayed sample at a step the live frames have equals that frame, bit for bit
// (deepEqual on numbers parsed from the same shortest text), over more than 150 steps.
function assertReplayed(replayed, frames) {
  const liveAt = new Map(frames.map((f) => [f.step, f]));
  let compared = 0;
  for (const x of replayed) {
    const f = liveAt.get(x.step);
    if (!f) continue;
    for (const k of ['xi', 'xi_dot', 'u', 'f_hat', 's', 'c_hat']) assert.deepEqual(x[k], f[k], `${k} at step ${x.step}`);
    compared++;
  }
  assert.ok(compared > 150, `replay compared ${compared} samples`);
}

test('frames carry the documented fields and arrive at the requested rate', async () => {
  const s = await createSession(server, { scenario, stream_hz: 30 });
  const sock = await openSocket(server, `/api/sessions/${s.id}/stream?hz=50`);
  const first = await sock.next((m) => m.type === 'state');
  assert.equal(first.state, 'running');
  await waitFor(() => samplesOf(sock).length >= 40, 5000, '40 frames');
  const frames = samplesOf(sock);
  for (const k of ['xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's']) {
    assert.equal(frames[0][k].length, 8, k);
  }
  assert.equal(frames[0].c_hat.length, 3);
  assert.equal(frames[0].session, s.id);
  for (let i = 1; i < frames.length; i++) {
    const dt = frames[i].t - frames[i - 1].t;
    assert.ok(Math.abs(dt - 0.02) < 1e-9, `frame ${i}: t step ${dt}, expected 0.02`);
  }
  // Arrival rate follows the wall clock (rate 1): 40 frames at 50 Hz span about 0.8 s.
  const span = (frames.at(-1)._received - frames[0]._received) / 1000;
  const simSpan = frames.at(-1).t - frames[0].t;
  assert.ok(Math.abs(span - simSpan) < 0.25, `wall ${span} s for ${simSpan} s of sim time`);
  await sock.close();

  // The session's default (stream_hz) applies without ?hz.
  const dflt = await openSocket(server, `/api/sessions/${s.id}/stream`);
  await waitFor(() => samplesOf(dflt).length >= 5, 5000, 'default-rate frames');
  const d = samplesOf(dflt);
  assert.ok(Math.abs(d[1].t - d[0].t - Math.round(1000 / 30) / 1000) < 1e-9);
  await dflt.close();
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('a live gain change takes effect at the reported time, shows in telemetry, and replays', async () => {
  const controllers = (await api(server, 'GET', '/api/controllers')).body;
  const live = await createSession(server, { scenario, history_hz: 1000 });
  const sock = await openSocket(server, `/api/sessions/${live.id}/stream?hz=1000`);
  await waitFor(() => samplesOf(sock).some((f) => f.t >= 0.2), 5000, 'frames past 0.2 s');

  const gains = live.gains;
  const name = Object.keys(gains).find((g) => typeof gains[g] === 'number' && gains[g] > 0);
  assert.ok(name, `a scalar gain in ${JSON.stringify(gains)} (${JSON.stringify(controllers).slice(0, 80)})`);
  const patch = { [name]: gains[name] * 3 };
  const r = await api(server, 'PATCH', `/api/sessions/${live.id}/gains`, patch);
  assert.equal(r.status, 200, JSON.stringify(r.body));
  const cmd = r.body.command;
  assert.equal(cmd.kind, 'gains');
  assert.equal(cmd.status, 'queued');
  assert.ok(cmd.t > 0.2);
  assert.equal(cmd.gains[name], gains[name] * 3);

  const applied = await sock.next((m) => m.type === 'command' && m.command.seq === cmd.seq);
  assert.equal(applied.command.status, 'applied');
  assert.equal(applied.command.t, cmd.t, 'applied at the time the response announced');
  assert.equal(applied.command.step, cmd.step);
  await waitFor(() => samplesOf(sock).some((f) => f.t >= cmd.t + 0.1), 5000, 'frames after the change');
  const now = (await api(server, 'GET', `/api/sessions/${live.id}`)).body;
  assert.equal(now.gains[name], gains[name] * 3, 'GET shows the current gains');
  await api(server, 'POST', `/api/sessions/${live.id}/stop`);
  const frames = samplesOf(sock);

  // The same scenario without the change: identical frames before cmd.t, different u from it on.
  // archive_hz as history_hz: an ended run's samples come from the archive once it holds the
  // run whole, from memory before, and both must carry every frame's step.
  const ref = await createSession(server, { scenario: { ...scenario, duration: cmd.t + 0.1 }, mode: 'fast', history_hz: 1000, archive_hz: 1000 });
  await waitForState(server, ref.id, 'finished');
  const refSamples = (await api(server, 'GET', `/api/sessions/${ref.id}/samples`)).body.samples;
  const refAt = new Map(refSamples.map((x) => [x.step, x]));
  let before = 0;
  let changedAt = null;
  for (const f of frames) {
    const other = refAt.get(f.step);
    if (!other) continue;
    if (f.t < cmd.t) {
      assert.deepEqual(f.u, other.u, `u at t=${f.t} before the change`);
      assert.deepEqual(f.xi, other.xi);
      before++;
    } else if (changedAt === null && JSON.stringify(f.u) !== JSON.stringify(other.u)) {
      changedAt = f.t;
    }
  }
  assert.ok(before > 100, `compared ${before} frames before the change`);
  assert.equal(changedAt, cmd.t, 'u first differs exactly at the applied time');

  // Scenario + command log replays to the same samples, the change included.
  const log = (await api(server, 'GET', `/api/sessions/${live.id}/commands`)).body.commands;
  const replay = await createSession(server, { scenario: { ...scenario, duration: cmd.t + 0.1 }, mode: 'fast', history_hz: 1000, archive_hz: 1000, replay: log });
  await waitForState(server, replay.id, 'finished');
  const replayed = (await api(server, 'GET', `/api/sessions/${replay.id}/samples`)).body.samples;
  assertReplayed(replayed, frames);
  await sock.close();
});

test('a live disturbance change is applied and logged', async () => {
  const s = await createSession(server, { scenario });
  const sock = await openSocket(server, `/api/sessions/${s.id}/stream?hz=1000`);
  await waitFor(() => samplesOf(sock).length > 20, 5000, 'frames');
  const terms = [{ type: 'constant', amplitude: [0, 0, 2, 0, 0, 0, 0, 0] }];
  const r = await api(server, 'PATCH', `/api/sessions/${s.id}/disturbance`, terms);
  assert.equal(r.status, 200, JSON.stringify(r.body));
  const applied = await sock.next((m) => m.type === 'command' && m.command.kind === 'disturbance');
  await waitFor(() => samplesOf(sock).some((f) => f.t >= applied.command.t), 5000, 'frame at the change');
  const at = samplesOf(sock).find((f) => f.t === applied.command.t);
  assert.deepEqual(at.f, [0, 0, 2, 0, 0, 0, 0, 0], 'true disturbance in the frame at the applied time');
  await sock.close();
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('a stalled client loses only its own frames, is told so, and is cut off; others keep full rate', async () => {
  const s = await createSession(server, { scenario: { ...scenario, dt: 0.0001 } });
  // The healthy client's queue holds about a second of frames, so a loaded test machine does
  // not make it lose any; the stalled ones overflow theirs (25 ms at 10 kHz) quickly.
  const healthy = await openSocket(server, `/api/sessions/${s.id}/stream?hz=250`);
  const slow = await openSocket(server, `/api/sessions/${s.id}/stream?hz=10000`);
  const stalled = await openSocket(server, `/api/sessions/${s.id}/stream?hz=10000`);
  let stalledClosed = false;
  stalled.ws.on('close', () => { stalledClosed = true; });
  slow.ws._socket.pause();
  stalled.ws._socket.pause();
  await new Promise((r) => setTimeout(r, 2000));
  slow.ws._socket.resume();
  const lost = await slow.next((m) => m.type === 'lost', 5000);
  assert.ok(lost.lost > 0, 'the slow client is told how many frames it lost');

  // The server cuts the stalled client off (it cannot see that while paused)...
  // How soon depends on how fast the socket buffers fill on a loaded machine: the deadline is
  // generous, the stall timeout (3 s) is what is tested.
  await waitFor(async () => (await api(server, 'GET', '/api/stats')).body.clients <= 2, 30000, 'the server to drop the stalled client');
  // ...and once it reads again it finds the connection closed.
  stalled.ws._socket.resume();
  await waitFor(() => stalledClosed, 5000, 'the stalled client to see the close');
  const frames = samplesOf(healthy);
  const healthyLost = healthy.messages.filter((m) => m.type === 'lost');
  assert.deepEqual(healthyLost, [], 'the healthy client lost nothing');
  assert.ok(frames.length > 600, `healthy client got ${frames.length} frames`);
  for (let i = 1; i < frames.length; i++) {
    assert.ok(Math.abs(frames[i].t - frames[i - 1].t - 0.004) < 1e-9, `healthy client gap at ${frames[i].t}`);
  }
  // The session went on while its clients stalled (timing itself is for the load benchmark).
  const info = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(info.state, 'running');
  assert.ok(info.t > frames.at(-1).t - 0.5, 'the session is ahead of what the healthy client saw');
  const stats = (await api(server, 'GET', '/api/stats')).body;
  assert.ok(stats.frames_dropped > 0);
  await healthy.close();
  await slow.close();
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

// A URDF vehicle (the arm3-pyp preset: models/arm3_pyp.urdf, 9 coordinates, given inline
// once more to check that both forms are the same vehicle): 9-wide frames, a gain tuned live
// by a joint's name, and the command log replaying the run bit for bit.
test('a 9-coordinate session streams its frames, is tuned by joint name and replays', async () => {
  const urdf = fs.readFileSync(new URL('../../models/arm3_pyp.urdf', import.meta.url), 'utf8');
  const armScenario = { preset: 'arm3-pyp', model: { urdf_text: urdf }, duration: null };
  const live = await createSession(server, { scenario: armScenario, history_hz: 1000 });
  assert.deepEqual(live.coordinates, ['x', 'y', 'z', 'phi', 'theta', 'psi', 'shoulder_pitch', 'wrist_yaw', 'wrist_pitch']);
  assert.equal(live.vehicle.bodies.length, 4);
  assert.equal(live.gains.k, 50, 'the preset gains, one value for all 9');
  const sock = await openSocket(server, `/api/sessions/${live.id}/stream?hz=1000`);
  await waitFor(() => samplesOf(sock).some((f) => f.t >= 0.2), 5000, 'frames past 0.2 s');
  for (const k of ['xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's']) assert.equal(samplesOf(sock)[0][k].length, 9, k);

  // A wrong count is refused naming the field; nothing is queued.
  const bad = await api(server, 'PATCH', `/api/sessions/${live.id}/gains`, { k: [1, 2, 3, 4, 5, 6, 7, 8] });
  assert.equal(bad.status, 400, JSON.stringify(bad.body));
  assert.equal(bad.body.error.path, 'gains.k');
  assert.match(bad.body.error.message, /expected 9 numbers \(x, y, z, phi, theta, psi, shoulder_pitch, wrist_yaw, wrist_pitch\)/);
  const r = await api(server, 'PATCH', `/api/sessions/${live.id}/gains`, { k: { wrist_yaw: 90 } });
  assert.equal(r.status, 200, JSON.stringify(r.body));
  const cmd = r.body.command;
  assert.deepEqual(cmd.gains.k, [50, 50, 50, 50, 50, 50, 50, 90, 50]);
  const applied = await sock.next((m) => m.type === 'command' && m.command.seq === cmd.seq);
  assert.equal(applied.command.status, 'applied');
  await waitFor(() => samplesOf(sock).some((f) => f.t >= cmd.t + 0.1), 5000, 'frames after the change');
  assert.deepEqual((await api(server, 'GET', `/api/sessions/${live.id}`)).body.gains.k, cmd.gains.k);
  await api(server, 'POST', `/api/sessions/${live.id}/stop`);
  const frames = samplesOf(sock);

  const log = (await api(server, 'GET', `/api/sessions/${live.id}/commands`)).body.commands;
  const replay = await createSession(server, { scenario: { ...armScenario, duration: cmd.t + 0.1 }, mode: 'fast',
    history_hz: 1000, archive_hz: 1000, replay: log });
  await waitForState(server, replay.id, 'finished');
  const replayed = (await api(server, 'GET', `/api/sessions/${replay.id}/samples`)).body.samples;
  assertReplayed(replayed, frames);
  await sock.close();
});

// External control law in the loop over the controller socket: `amsim controller` driving a
// session gives the built-in law's samples bit for bit (lockstep), replay needs no
// controller, and every error path has its documented outcome.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { once } from 'node:events';
import fs from 'node:fs';
import os from 'node:os';
import { startServer, api, createSession, waitForState, openSocket, tempDataDir, AMSIM } from './harness.mjs';

let server;
before(async () => { server = await startServer(['--no-archive']); });
after(async () => { await server.stop(); });

const base = { preset: 'paper', duration: 0.3, dt: 0.001 };
const external = (fields = {}, observer = { enabled: false }) => ({
  ...base, controller: { type: 'external', external: { transport: 'websocket', ...fields }, observer },
});

// Runs `amsim controller` to its exit; resolves to {code, stderr}.
async function runController(sessionId, law, extra = [], on = server) {
  const proc = spawn(AMSIM, ['controller', '--transport', 'websocket', '--session', sessionId, '--law', law,
    '--server', on.base, ...extra], { stdio: ['ignore', 'ignore', 'pipe'] });
  let stderr = '';
  proc.stderr.on('data', (d) => { stderr += d; });
  const timer = setTimeout(() => proc.kill('SIGKILL'), 30000);
  const [code] = await once(proc, 'exit');
  clearTimeout(timer);
  return { code, stderr };
}

const samplesOf = async (id, on = server) => (await api(on, 'GET', `/api/sessions/${id}/samples`)).body;
const compared = ['t', 'xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f'];

function assertSameSamples(a, b) {
  for (const key of compared) assert.deepEqual(a[key] ?? a.samples?.map((s) => s[key]), b[key] ?? b.samples?.map((s) => s[key]), `${key} identical`);
}

async function builtIn(type, observer, dt) {
  const s = await createSession(server, { scenario: { ...base, dt, controller: { type, observer } }, mode: 'fast' });
  return waitForState(server, s.id, ['finished', 'diverged'], 30000);
}

// smc at dt = 1 ms (301 instants); anftsmc with the observer at the paper's dt = 0.1 ms (3001);
// each over the JSON and the binary encoding.
for (const [law, observer, dt, encoding] of [
  ['smc', { enabled: false }, 0.001, 'json'], ['smc', { enabled: false }, 0.001, 'binary'],
  ['anftsmc', { enabled: true }, 0.0001, 'json'], ['anftsmc', { enabled: true }, 0.0001, 'binary'],
]) {
  test(`amsim controller --law ${law} --encoding ${encoding} over WebSocket equals the built-in ${law} (lockstep)`, async () => {
    const instants = Math.round(0.3 / dt) + 1;
    const ext = await createSession(server, { scenario: { ...external({}, observer), dt }, mode: 'fast' });
    assert.equal(ext.controller, 'external');
    assert.equal(ext.controller_link.connected, false);
    const { code, stderr } = await runController(ext.id, law, ['--encoding', encoding]);
    assert.equal(code, 0, stderr);
    const done = await waitForState(server, ext.id, 'finished');
    const ref = await builtIn(law, observer, dt);
    assert.equal(done.steps, ref.steps);
    for (const key of ['rms', 'max_abs', 'final', 'settling_time', 'chattering', 'peak_u', 'integral_u_sq'])
      assert.deepEqual(done.metrics[key], ref.metrics[key], `${key} identical`);
    assertSameSamples(await samplesOf(ext.id), await samplesOf(ref.id));
    const link = done.controller_link;
    assert.equal(link.requests, instants);
    assert.equal(link.commands, instants);
    assert.equal(link.timeouts, 0);
    assert.ok(link.round_trip.p50 > 0 && link.round_trip.p99 >= link.round_trip.p50);

    // Replay: the logged u, no controller attached, the same samples.
    const r = await api(server, 'POST', `/api/sessions/${ext.id}/replay`, { mode: 'fast' });
    assert.equal(r.status, 201, JSON.stringify(r.body));
    const replayed = await waitForState(server, r.body.id, 'finished');
    assert.equal(replayed.controller_link.transport, 'replay');
    assert.equal(replayed.controller_link.replayed_controls, instants);
    assert.deepEqual(replayed.metrics, done.metrics);
    assertSameSamples(await samplesOf(r.body.id), await samplesOf(ext.id));
  });
}

// A URDF vehicle of 9 coordinates (models/arm3_pyp.urdf: 6 + 3 joints), given inline: the
// requests carry 9-element vectors and a 9 x 9 M0 (binary: version 2 frames), `amsim
// controller` sizes its law to them, and the run equals the built-in law's bit for bit.
const ARM3 = fs.readFileSync(new URL('../../models/arm3_pyp.urdf', import.meta.url), 'utf8');
const arm3 = (controller, dt = 0.001) => ({ ...base, dt, model: { urdf_text: ARM3 }, controller });

// smc at dt = 1 ms; anftsmc with the observer at 0.1 ms (at 1 ms it diverges on this
// vehicle, built-in or external alike).
for (const [law, observer, dt, encoding] of [
  ['smc', { enabled: false }, 0.001, 'json'], ['smc', { enabled: false }, 0.001, 'binary'],
  ['anftsmc', { enabled: true }, 0.0001, 'json'], ['anftsmc', { enabled: true }, 0.0001, 'binary'],
]) {
  test(`a 9-coordinate URDF vehicle: amsim controller --law ${law} --encoding ${encoding} equals the built-in ${law} (lockstep)`, async () => {
    const instants = Math.round(0.3 / dt) + 1;
    const ext = await createSession(server, {
      scenario: arm3({ type: 'external', external: { transport: 'websocket' }, observer }, dt), mode: 'fast' });
    const { code, stderr } = await runController(ext.id, law, ['--encoding', encoding]);
    assert.equal(code, 0, stderr);
    const done = await waitForState(server, ext.id, 'finished');
    const ref = await waitForState(server, (await createSession(server, {
      scenario: arm3({ type: law, observer }, dt), mode: 'fast' })).id, ['finished', 'diverged'], 30000);
    assert.equal(ref.state, 'finished', ref.reason);
    assert.equal(done.steps, ref.steps);
    assert.deepEqual(done.metrics, ref.metrics);
    const [a, b] = [await samplesOf(ext.id), await samplesOf(ref.id)];
    const xi = a.xi ?? a.samples?.map((s) => s.xi);
    assert.equal(xi[0].length, 9, 'samples of 9 coordinates');
    assertSameSamples(a, b);
    assert.equal(done.controller_link.commands, instants);
    assert.equal(done.controller_link.rejected, 0);

    // Replay of the 9-value log: no controller, the same samples.
    const r = await api(server, 'POST', `/api/sessions/${ext.id}/replay`, { mode: 'fast' });
    assert.equal(r.status, 201, JSON.stringify(r.body));
    const replayed = await waitForState(server, r.body.id, 'finished');
    assert.equal(replayed.controller_link.replayed_controls, instants);
    assertSameSamples(await samplesOf(r.body.id), a);
  });
}

test('a 9-coordinate session asks with 9-element vectors and refuses a u of another length, naming the coordinates', async () => {
  const s = await createSession(server, {
    scenario: arm3({ type: 'external', external: { transport: 'websocket', timeout: 10 }, observer: { enabled: false } }), mode: 'fast' });
  const sock = await openSocket(server, `/api/sessions/${s.id}/control`);
  const req = await sock.next((m) => m.type === 'control_request');
  for (const key of ['xi', 'xi_dot', 'xi_ref', 'xi_ref_dot', 'xi_ref_ddot', 'e', 'e_dot', 'C0_xidot', 'G0'])
    assert.equal(req[key].length, 9, key);
  assert.equal(req.M0.length, 9);
  assert.ok(req.M0.every((row) => row.length === 9));

  for (const n of [8, 10]) {
    sock.ws.send(JSON.stringify({ op: 'control', seq: 0, u: Array(n).fill(0) }));
    const refused = await sock.next((m) => m.type === 'error');
    assert.equal(refused.status, 400);
    assert.equal(refused.error.code, 'invalid_length');
    assert.equal(refused.error.path, 'u');
    assert.equal(refused.error.message, `u has ${n} values; the vehicle has 9 coordinates (x, y, z, phi, theta, psi, `
      + 'shoulder_pitch, wrist_yaw, wrist_pitch): one number per coordinate');
  }
  // A binary command of 8 float64: the same error.
  const frame = Buffer.alloc(24 + 8 * 8);
  frame.write('AMCM', 0, 'ascii');
  frame.writeUInt16LE(1, 4);
  frame.writeUInt16LE(8, 6);
  frame.writeUInt32LE(1, 8);
  sock.ws.send(frame);
  const binary = await sock.next((m) => m.type === 'error');
  assert.equal(binary.error.code, 'invalid_length');
  assert.match(binary.error.message, /^u has 8 values; the vehicle has 9 coordinates/);
  const nan = [0, 0, 0, 0, 0, 0, 0, null, 0];
  sock.ws.send(JSON.stringify({ op: 'control', seq: 0, u: nan }));
  const notFinite = await sock.next((m) => m.type === 'error');
  assert.equal(notFinite.error.code, 'out_of_range');
  assert.equal(notFinite.error.path, 'u.7');
  assert.match(notFinite.error.message, /wrist_yaw/);

  const d = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(d.steps, 0, 'nothing was applied');
  assert.equal(d.controller_link.rejected, 4);
  sock.ws.send(JSON.stringify({ op: 'control', seq: 0, u: [0, 0, 30, 0, 0, 0, 0, 0, 0] }));
  await sock.next((m) => m.type === 'control_request' && m.seq === 1);
  await sock.close();
});

test('one amsim controller process drives three sessions, each with its own law, each equal to the built-in law, and reports each', async () => {
  // ANFTSMC: its adaptive gains are the law's state, so a law shared between the sessions
  // would mix their instants and differ from the built-in run.
  const dt = 0.0001, instants = Math.round(0.3 / dt) + 1;
  const sessions = [];
  for (let i = 0; i < 3; i++) sessions.push(await createSession(server, { scenario: { ...external(), dt }, mode: 'fast' }));
  const statsFile = `${fs.mkdtempSync(`${os.tmpdir()}/amsim-ctl-`)}/stats.json`;
  const { code, stderr } = await runController(sessions[0].id, 'anftsmc',
    ['--session', sessions[1].id, '--session', sessions[2].id, '--encoding', 'binary', '--stats', statsFile]);
  assert.equal(code, 0, stderr);
  const ref = await builtIn('anftsmc', { enabled: false }, dt);
  const refSamples = await samplesOf(ref.id);
  for (const s of sessions) {
    const done = await waitForState(server, s.id, 'finished');
    assert.deepEqual(done.metrics, ref.metrics);
    assertSameSamples(await samplesOf(s.id), refSamples);
    assert.equal(done.controller_link.commands, instants);
    assert.match(stderr, new RegExp(`session ${s.id} is finished \\(${instants} requests answered, inter-arrival p50 `));
  }
  const report = JSON.parse(fs.readFileSync(statsFile, 'utf8'));
  fs.rmSync(statsFile.replace(/\/stats\.json$/, ''), { recursive: true, force: true });
  assert.equal(report.transport, 'websocket');
  assert.equal(report.encoding, 'binary');
  assert.deepEqual(report.sessions.map((r) => [r.session, r.end, r.answered]), sessions.map((s) => [s.id, 'finished', instants]));
  for (const r of report.sessions) {
    assert.equal(r.inter_arrival.count, instants - 1);
    assert.ok(r.inter_arrival.p50 > 0 && r.inter_arrival.p99 >= r.inter_arrival.p50 && r.inter_arrival.max >= r.inter_arrival.p99, JSON.stringify(r));
    assert.ok(r.inter_arrival.resolution > 0 && r.inter_arrival.resolution < 0.05);
  }
});

test('amsim controller refuses a session given twice, and one it cannot reach fails only that session', async () => {
  const s = await createSession(server, { scenario: { ...external(), dt: 0.001 }, mode: 'fast' });
  const twice = await runController(s.id, 'smc', ['--session', s.id]);
  assert.equal(twice.code, 2);
  assert.match(twice.stderr, new RegExp(`--session ${s.id} is given twice`));
  const mixed = await runController(s.id, 'smc', ['--session', 'no-such-session']);
  assert.equal(mixed.code, 1, mixed.stderr);
  assert.match(mixed.stderr, /session no-such-session is not driven to its end: cannot open the controller socket of session no-such-session/);
  assert.match(mixed.stderr, new RegExp(`session ${s.id} is finished`));
  assert.equal((await waitForState(server, s.id, 'finished')).state, 'finished');
});

for (const [vehicle, scenarioOf] of [
  ['the paper vehicle', () => external({ sync: 'lockstep' }, { enabled: true })],
  ['a 9-coordinate URDF vehicle', () => arm3({ type: 'external', external: { transport: 'websocket', sync: 'lockstep' }, observer: { enabled: false } })],
]) test(`an archived external run of ${vehicle} replays from the archive after a restart, bit for bit, with no controller`, async () => {
  const dir = tempDataDir();
  try {
    let srv = await startServer(['--data-dir', dir]);
    // With the observer on top, the replay must also rebuild f_hat from the same u.
    const ext = await createSession(srv, { scenario: scenarioOf(), mode: 'fast' });
    const { code, stderr } = await runController(ext.id, 'smc', [], srv);
    assert.equal(code, 0, stderr);
    const done = await waitForState(srv, ext.id, 'finished');
    const original = await samplesOf(ext.id, srv);
    const log = (await api(srv, 'GET', `/api/sessions/${ext.id}/commands`)).body;
    assert.equal(log.controls.length, 301);
    await srv.stop();

    srv = await startServer(['--data-dir', dir]);
    try {
      const archived = (await api(srv, 'GET', `/api/sessions/${ext.id}/commands`)).body;
      assert.deepEqual(archived.controls, log.controls, 'the applied-control log is in the archive');
      const r = await api(srv, 'POST', `/api/sessions/${ext.id}/replay`, { mode: 'fast' });
      assert.equal(r.status, 201, JSON.stringify(r.body));
      const replayed = await waitForState(srv, r.body.id, 'finished');
      assert.equal(replayed.controller_link.transport, 'replay');
      assert.equal(replayed.controller_link.replayed_controls, 301);
      assert.deepEqual(replayed.metrics, done.metrics);
      assertSameSamples(await samplesOf(r.body.id, srv), original);
    } finally {
      await srv.stop();
    }
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('a realtime lockstep session keeps to the wall clock while its controller answers', async () => {
  const ext = await createSession(server, {
    scenario: { ...external(), duration: 0.3, controller: { type: 'external', sample_period: 0.005 } }, mode: 'realtime',
  });
  const started = Date.now();
  const { code, stderr } = await runController(ext.id, 'smc');
  assert.equal(code, 0, stderr);
  const elapsed = Date.now() - started;
  assert.ok(elapsed >= 290 && elapsed < 3000, `finished in ${elapsed} ms of wall time for 0.3 s`);
  const done = await waitForState(server, ext.id, 'finished');
  assert.equal(done.controller_link.commands, 61);
});

// A hand-written controller on the socket: answers with `answer(request)` (null: no answer).
// Requests that came before the handler was attached are in sock.messages: answer them too.
function answerRequests(sock, reply) {
  const onRequest = (m) => { if (m.type === 'control_request') reply(m); };
  for (const m of sock.messages.splice(0)) onRequest(m);
  sock.ws.on('message', (data) => onRequest(JSON.parse(data.toString())));
}

async function handController(id, answer = () => Array(8).fill(0)) {
  const sock = await openSocket(server, `/api/sessions/${id}/control`);
  answerRequests(sock, (m) => {
    const u = answer(m);
    if (u) sock.ws.send(JSON.stringify({ op: 'control', seq: m.seq, u }));
  });
  return sock;
}

test('wrong seq is ignored, NaN and 7-element u are rejected, a second controller gets 409', async () => {
  const s = await createSession(server, { scenario: external({ timeout: 10 }), mode: 'fast' });
  const sock = await openSocket(server, `/api/sessions/${s.id}/control`);
  const req = await sock.next((m) => m.type === 'control_request');
  assert.equal(req.seq, 0);
  assert.equal(req.M0.length, 8);
  assert.equal(req.M0[0].length, 8);
  for (const key of ['t', 'Ts', 'xi', 'xi_dot', 'xi_ref', 'xi_ref_dot', 'xi_ref_ddot', 'e', 'e_dot', 'C0_xidot', 'G0'])
    assert.ok(key in req, key);

  sock.ws.send(JSON.stringify({ op: 'control', seq: 5, u: Array(8).fill(0) }));
  const ignored = await sock.next((m) => m.type === 'control_ignored');
  assert.equal(ignored.seq, 5);
  assert.equal(ignored.awaited, 0);

  sock.ws.send(JSON.stringify({ op: 'control', seq: 0, u: [0, 0, 0, null, 0, 0, 0, 0] }));
  const nan = await sock.next((m) => m.type === 'error');
  assert.equal(nan.error.code, 'out_of_range');
  assert.equal(nan.error.path, 'u.3');

  sock.ws.send(JSON.stringify({ op: 'control', seq: 0, u: Array(7).fill(0) }));
  const short = await sock.next((m) => m.type === 'error');
  assert.equal(short.error.code, 'invalid_length');
  assert.equal(short.error.path, 'u');

  const second = await openSocket(server, `/api/sessions/${s.id}/control`);
  const refused = await second.next((m) => m.type === 'error');
  assert.equal(refused.status, 409);
  assert.equal(refused.error.code, 'controller_connected');
  await once(second.ws, 'close');

  const d = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(d.steps, 0, 'nothing was applied');
  assert.equal(d.controller_link.ignored, 1);
  assert.equal(d.controller_link.rejected, 2);
  assert.equal(d.controller_link.connected, true);

  // Disconnect, reconnect: the pending request comes again and the run resumes.
  await sock.close();
  const again = await handController(s.id);
  await waitForState(server, s.id, 'finished');
  const after = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(after.controller_link.connects, 2);
  assert.equal(after.controller_link.commands, 301);
  await again.close();
});

test('a controller that stops answering: failed naming the seq (stop), or held (hold)', async () => {
  const stop = await createSession(server, { scenario: external({ timeout: 0.3 }), mode: 'fast' });
  const a = await handController(stop.id, (m) => (m.seq < 50 ? Array(8).fill(0) : null));
  const failed = await waitForState(server, stop.id, 'failed', 5000);
  assert.match(failed.reason, /seq 50\b/);
  assert.equal(failed.steps, 50);
  assert.equal(failed.controller_link.timeouts, 1);
  await a.close();

  const hold = await createSession(server, { scenario: external({ timeout: 0.2, on_timeout: 'hold' }), mode: 'fast' });
  const b = await handController(hold.id, (m) => (m.seq < 295 ? Array(8).fill(0) : null));
  const held = await waitForState(server, hold.id, 'finished', 10000);
  assert.equal(held.controller_link.timeouts, 6);
  await b.close();
  assert.equal((await api(server, 'GET', '/api/health')).status, 200);
});

test('latest mode with a slow controller counts late instants and never stalls', async () => {
  const s = await createSession(server, {
    scenario: { ...external({ sync: 'latest' }), duration: 0.5, controller: { type: 'external', sample_period: 0.01, external: { sync: 'latest' } } },
    mode: 'realtime',
  });
  const started = Date.now();
  const sock = await openSocket(server, `/api/sessions/${s.id}/control`);
  answerRequests(sock, (m) => {
    // Every other request (seq a multiple of 20 steps) is answered 25 ms late: more than the 10 ms period.
    const delay = m.seq % 20 === 0 ? 25 : 0;
    setTimeout(() => sock.ws.send(JSON.stringify({ op: 'control', seq: m.seq, u: Array(8).fill(0) })), delay);
  });
  const done = await waitForState(server, s.id, 'finished', 10000);
  assert.ok(Date.now() - started < 2500, 'real time was kept');
  assert.ok(done.controller_link.late >= 10, `late ${done.controller_link.late}`);
  assert.equal(done.controller_link.timeouts, 0);
  await sock.close();
});

test('/api/ws offers the same operation', async () => {
  const s = await createSession(server, { scenario: external(), mode: 'fast' });
  const sock = await openSocket(server, '/api/ws');
  const attached = await sock.request('control_attach', { session: s.id });
  assert.equal(attached.result.attached, true);
  answerRequests(sock, (m) => sock.ws.send(JSON.stringify({ op: 'control', id: `c${m.seq}`, session: s.id, seq: m.seq, u: Array(8).fill(0) })));
  await waitForState(server, s.id, 'finished');
  await sock.close();
  const notExternal = await createSession(server, { scenario: { ...base, controller: { type: 'smc' } }, mode: 'fast' });
  const sock2 = await openSocket(server, '/api/ws');
  const refused = await sock2.request('control_attach', { session: notExternal.id });
  assert.equal(refused.error.code, 'not_external');
  await sock2.close();
});

// What the computed-torque PD examples (KP 40000, KD 400: 200 rad/s error dynamics) reach on
// the 0.5 s paper run, with headroom (fast runs are deterministic; both examples measured
// x 5.0e-4, y 0.115, z 0.688, phi 2.6e-5, theta 0.012, psi 0.115, q1 0.058, q2 1.81).
// Every coordinate but q2 is driven to its reference by the end (final |e| < 0.01). A PD
// law has only stiffness against the disturbance on the light second joint: its error
// settles near f / (M0_q2 KP) <= 1 N m / (1.2e-5 kg m^2 * 40000) = 2.08 rad
// (examples/computed_torque_pd.py), which bounds q2's RMS.
const kExampleRmsBound = { x: 0.002, y: 0.15, z: 0.8, phi: 1e-4, theta: 0.02, psi: 0.15, q1: 0.08, q2: 2.08 };

// Runs an example controller (argsFor(server URL, session id) gives its command line) on a
// fresh 0.5 s paper session to its exit, and checks what each example must do: exit 0 when
// the session ends, every request answered, bounded errors.
async function runExample(interpreter, argsFor) {
  const s = await createSession(server, {
    scenario: { preset: 'paper', duration: 0.5, controller: { type: 'external' } }, mode: 'fast',
  });
  const proc = spawn(interpreter, argsFor(`ws://127.0.0.1:${server.port}`, s.id), { stdio: ['ignore', 'ignore', 'pipe'] });
  let stderr = '';
  proc.stderr.on('data', (d) => { stderr += d; });
  const timer = setTimeout(() => proc.kill('SIGKILL'), 60000);
  const [code] = await once(proc, 'exit');
  clearTimeout(timer);
  assert.equal(code, 0, stderr);
  const done = await waitForState(server, s.id, 'finished');
  assert.equal(done.controller_link.timeouts, 0);
  assert.equal(done.controller_link.commands, done.controller_link.requests, 'every request answered');
  for (const [name, bound] of Object.entries(kExampleRmsBound)) {
    const rms = done.metrics.rms[name];
    assert.ok(Number.isFinite(rms) && rms < bound, `rms ${name} = ${rms}, expected < ${bound}`);
  }
  for (const name of ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1'])
    assert.ok(Math.abs(done.metrics.final[name]) < 0.01, `final error of ${name} = ${done.metrics.final[name]}`);
  return done;
}

const example = (name) => new URL(`../../examples/${name}`, import.meta.url).pathname;

test('the Python computed-torque example finishes the paper scenario with bounded errors, over JSON and binary (struct) alike', async () => {
  const args = (url, id) => [example('computed_torque_pd.py'), '--server', url, '--session', id];
  const json = await runExample('/usr/bin/python3', args);
  const binary = await runExample('/usr/bin/python3', (url, id) => [...args(url, id), '--encoding', 'binary']);
  assert.deepEqual(binary.metrics, json.metrics, 'the same run bit for bit');
});

test('the Node PD example (examples/pd_controller.mjs, its own ws from examples/package.json) finishes the paper scenario, over JSON and binary (DataView) alike', async () => {
  const json = await runExample(process.execPath, (url, id) => [example('pd_controller.mjs'), url, id]);
  const binary = await runExample(process.execPath, (url, id) => [example('pd_controller.mjs'), url, id, '--binary']);
  assert.deepEqual(binary.metrics, json.metrics, 'the same run bit for bit');
});

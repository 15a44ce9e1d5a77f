// External control over DDS (docs/external-control.md): a real `amsim serve` with the
// loopback profile; sessions with controller.external.transport = "dds" answered by
// `amsim controller --transport dds` (bit for bit the built-in law, lockstep) and by a
// Cyclone DDS C controller (another vendor, idlc types of the same IDL), including the
// documented outcome of a wrong seq and a NaN u, a controller that leaves and another that
// takes over, and the ROS 2 mirror topics. Every controller starts after its session was
// created, so each also shows that a late reader gets the pending request.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { AMSIM, CYCLONE_CONTROLLER, PROFILE, start, api, waitFor, cycloneReaderV2, bySession } from './dds_harness.mjs';
import { openSocket } from '../server/harness.mjs';

const DOMAIN = 141;
let server;
let base;
let port;

before(async () => {
  server = start(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--workers', '2', '--no-archive',
    '--dds-profile', PROFILE, '--dds-domain', String(DOMAIN), '--dds-ros2']);
  await waitFor(() => /listening on 127\.0\.0\.1:\d+/.test(server.stdout), 10000, `the server: ${server.stderr}`);
  port = Number(server.stdout.match(/listening on 127\.0\.0\.1:(\d+)/)[1]);
  base = `http://127.0.0.1:${port}`;
});
after(async () => { assert.equal(await server.stop(), 0, server.stderr); });

const scenario = (controller, dt, duration = 0.3) => ({ preset: 'paper', dt, duration, controller });
const external = (observer, fields = {}) => ({
  type: 'external', external: { transport: 'dds', timeout: 20, ...fields }, observer,
});

async function create(body) {
  const r = await api(base, 'POST', '/api/sessions', body);
  assert.equal(r.status, 201, JSON.stringify(r.body));
  return r.body;
}

async function finished(id, ms = 60000) {
  let d;
  await waitFor(async () => {
    d = (await api(base, 'GET', `/api/sessions/${id}`)).body;
    return !['running', 'paused'].includes(d.state);
  }, ms, `session ${id} to end`);
  return d;
}

const compared = ['t', 'xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f'];
const samplesOf = async (id) => (await api(base, 'GET', `/api/sessions/${id}/samples`)).body;

// smc at dt = 1 ms (301 instants); anftsmc with the observer at the paper's dt = 0.1 ms.
for (const [law, observer, dt] of [['smc', { enabled: false }, 0.001], ['anftsmc', { enabled: true }, 0.0001]]) {
  test(`amsim controller --transport dds --law ${law} equals the built-in ${law} (lockstep)`, async () => {
    const instants = Math.round(0.3 / dt) + 1;
    const ext = await create({ scenario: scenario(external(observer), dt), mode: 'fast' });
    assert.equal(ext.controller_link.transport, 'dds');
    assert.equal(ext.controller_link.connected, false, 'no controller on the bus yet');
    const ctl = start(AMSIM, ['controller', '--transport', 'dds', '--dds-domain', String(DOMAIN),
      '--dds-profile', PROFILE, '--session', ext.id, '--law', law]);
    assert.equal(await ctl.wait(90000), 0, ctl.stderr);
    assert.match(ctl.stderr, /is finished/);
    const done = await finished(ext.id);
    assert.equal(done.state, 'finished', done.reason);

    const ref = await finished((await create({ scenario: scenario({ type: law, observer }, dt), mode: 'fast' })).id);
    assert.equal(done.steps, ref.steps);
    for (const key of ['rms', 'max_abs', 'final', 'settling_time', 'chattering', 'peak_u', 'integral_u_sq'])
      assert.deepEqual(done.metrics[key], ref.metrics[key], `${key} identical`);
    const [a, b] = [await samplesOf(ext.id), await samplesOf(ref.id)];
    assert.ok(a.samples?.length > 10 || a.t?.length > 10, 'samples to compare');
    for (const key of compared)
      assert.deepEqual(a[key] ?? a.samples?.map((s) => s[key]), b[key] ?? b.samples?.map((s) => s[key]), `${key} identical`);

    const link = done.controller_link;
    assert.equal(link.requests, instants);
    assert.equal(link.commands, instants);
    assert.equal(link.applied, instants);
    assert.equal(link.rejected, 0);
    // Its requests go on v1 and v2 (--dds-topics both): the controller answers each seq once.
    assert.equal(link.ignored, 0, JSON.stringify(link));
    assert.equal(link.timeouts, 0);
    assert.ok(link.connects >= 1, JSON.stringify(link));
    assert.equal(link.round_trip.count, instants);
  });
}

// A URDF vehicle of 9 coordinates (models/arm3_pyp.urdf, inline): its requests are on
// amsim/v2/control_request only (v1 carries 8 coordinates), `amsim controller` answers them
// on amsim/v2/control_command with a law sized to 9, and the run equals the built-in law's.
const ARM3 = fs.readFileSync(new URL('../../models/arm3_pyp.urdf', import.meta.url), 'utf8');
const arm3 = (controller, dt, duration = 0.3) => ({ ...scenario(controller, dt, duration), model: { urdf_text: ARM3 } });

// anftsmc at 0.1 ms: at 1 ms it diverges on this vehicle, built-in or external alike.
for (const [law, observer, dt] of [['smc', { enabled: false }, 0.001], ['anftsmc', { enabled: true }, 0.0001]]) {
  test(`a 9-coordinate URDF vehicle over DDS v2: amsim controller --law ${law} equals the built-in ${law} (lockstep)`, async () => {
    const instants = Math.round(0.3 / dt) + 1;
    const ext = await create({ scenario: arm3(external(observer), dt), mode: 'fast' });
    // The pending request, as another vendor's v2 reader sees it: 9 elements, M0 9 x 9.
    const v2 = cycloneReaderV2(DOMAIN, ['control_request']);
    try {
      const pending = () => bySession(v2.lines().filter((l) => l.topic === 'amsim/v2/control_request')).get(ext.id) || [];
      await waitFor(() => pending().length > 0, 15000, `the pending v2 request of ${ext.id}`);
      const [r] = pending();
      assert.equal(r.seq, 0);
      for (const f of ['xi', 'xi_dot', 'xi_ref', 'xi_ref_dot', 'xi_ref_ddot', 'e', 'e_dot', 'C0_xidot', 'G0'])
        assert.equal(r[f].length, 9, f);
      assert.equal(r.M0.length, 81);
    } finally {
      await v2.stop();
    }
    const ctl = start(AMSIM, ['controller', '--transport', 'dds', '--dds-domain', String(DOMAIN),
      '--dds-profile', PROFILE, '--session', ext.id, '--law', law]);
    assert.equal(await ctl.wait(90000), 0, ctl.stderr);
    assert.match(ctl.stderr, new RegExp(`session ${ext.id} is finished \\(${instants} requests answered`));
    const done = await finished(ext.id);
    assert.equal(done.state, 'finished', done.reason);
    const ref = await finished((await create({ scenario: arm3({ type: law, observer }, dt), mode: 'fast' })).id);
    assert.equal(ref.state, 'finished', ref.reason);
    assert.equal(done.steps, ref.steps);
    assert.deepEqual(done.metrics, ref.metrics);
    const [a, b] = [await samplesOf(ext.id), await samplesOf(ref.id)];
    assert.equal((a.xi ?? a.samples.map((x) => x.xi))[0].length, 9, 'samples of 9 coordinates');
    for (const key of compared)
      assert.deepEqual(a[key] ?? a.samples?.map((x) => x[key]), b[key] ?? b.samples?.map((x) => x[key]), `${key} identical`);
    const link = done.controller_link;
    assert.equal(link.requests, instants);
    assert.equal(link.commands, instants);
    assert.equal(link.rejected, 0);
    assert.equal(link.ignored, 0, 'each seq answered once');
    assert.equal(link.timeouts, 0);
  });
}

test('a Cyclone DDS v2 controller drives a 9-coordinate session; a u one short and a NaN u are rejected, naming the coordinates', async () => {
  const s = await create({ scenario: arm3(external({ enabled: false }), 0.001, 0.05), mode: 'fast' });
  const stream = await openSocket({ port }, `/api/sessions/${s.id}/stream`);
  const ctl = start(CYCLONE_CONTROLLER, ['--loopback', '--domain', String(DOMAIN), '--session', s.id, '--v2',
    '--timeout', '60', '--short-u-at', '5', '--nan-at', '10']);
  assert.equal(await ctl.wait(70000), 0, ctl.stderr);
  assert.match(ctl.stderr, /requests of 9 coordinates/);
  assert.match(ctl.stderr, /answered 51; session .* is finished/);
  const done = await finished(s.id);
  assert.equal(done.state, 'finished', done.reason);
  const link = done.controller_link;
  assert.equal(link.rejected, 2, JSON.stringify(link));
  assert.equal(link.commands, 51);
  assert.equal(link.timeouts, 0);
  const short = await stream.next((m) => m.type === 'control_rejected' && m.seq === 5);
  assert.equal(short.error, 'u has 8 values; the vehicle has 9 coordinates (x, y, z, phi, theta, psi, shoulder_pitch, '
    + 'wrist_yaw, wrist_pitch): one number per coordinate');
  const nan = await stream.next((m) => m.type === 'control_rejected' && m.seq === 10);
  assert.match(nan.error, /u\[3\] \(phi\)/);
  await stream.close();
});

test('one amsim controller participant drives two DDS sessions, each with its own law, each equal to the built-in law', async () => {
  const dt = 0.001, instants = Math.round(0.3 / dt) + 1;
  const a = await create({ scenario: scenario(external({ enabled: false }), dt), mode: 'fast' });
  const b = await create({ scenario: scenario(external({ enabled: false }), dt), mode: 'fast' });
  const ctl = start(AMSIM, ['controller', '--transport', 'dds', '--dds-domain', String(DOMAIN),
    '--dds-profile', PROFILE, '--session', a.id, '--session', b.id, '--law', 'smc']);
  assert.equal(await ctl.wait(90000), 0, ctl.stderr);
  assert.match(ctl.stderr, new RegExp(`on DDS domain ${DOMAIN} for sessions ${a.id}, ${b.id}`));
  const ref = await finished((await create({ scenario: scenario({ type: 'smc', observer: { enabled: false } }, dt), mode: 'fast' })).id);
  const refSamples = await samplesOf(ref.id);
  for (const s of [a, b]) {
    assert.match(ctl.stderr, new RegExp(`session ${s.id} is finished \\(${instants} requests answered`));
    const done = await finished(s.id);
    assert.equal(done.state, 'finished', done.reason);
    assert.deepEqual(done.metrics, ref.metrics);
    const samples = await samplesOf(s.id);
    for (const key of compared)
      assert.deepEqual(samples[key] ?? samples.samples?.map((x) => x[key]), refSamples[key] ?? refSamples.samples?.map((x) => x[key]), `${key} identical`);
    assert.equal(done.controller_link.commands, instants);
  }
});

test('a Cyclone DDS controller drives a session to finished', async () => {
  const s = await create({ scenario: scenario(external({ enabled: false }), 0.001, 0.2), mode: 'fast' });
  const ctl = start(CYCLONE_CONTROLLER, ['--loopback', '--domain', String(DOMAIN), '--session', s.id, '--timeout', '60']);
  assert.equal(await ctl.wait(70000), 0, ctl.stderr);
  assert.match(ctl.stderr, /answered 201; session .* is finished/);
  const done = await finished(s.id);
  assert.equal(done.state, 'finished', done.reason);
  assert.equal(done.controller_link.requests, 201);
  assert.equal(done.controller_link.commands, 201);
  assert.equal(done.controller_link.ignored, 0);
  assert.ok(done.controller_link.connected, 'a DDS controller counts as connected');
  // Bounded: the computed-torque PD law brings the vehicle and the first joint to the
  // reference (from a 6 m start in z); the light second joint keeps the steady error a PD
  // law leaves under the disturbance (as examples/computed_torque_pd.py does), still finite.
  for (const [name, v] of Object.entries(done.metrics.final)) {
    assert.ok(Number.isFinite(v), `${name} finite`);
    if (name !== 'q2') assert.ok(Math.abs(v) < 0.05, `${name}: ${JSON.stringify(done.metrics.final)}`);
  }
});

test('over DDS a wrong seq is ignored and a NaN u rejected: counted, reported on the session', async () => {
  const s = await create({ scenario: scenario(external({ enabled: false }), 0.001, 0.05), mode: 'fast' });
  const stream = await openSocket({ port }, `/api/sessions/${s.id}/stream`);
  const ctl = start(CYCLONE_CONTROLLER, ['--loopback', '--domain', String(DOMAIN), '--session', s.id,
    '--timeout', '60', '--wrong-seq-at', '5', '--nan-at', '10']);
  assert.equal(await ctl.wait(70000), 0, ctl.stderr);
  const done = await finished(s.id);
  assert.equal(done.state, 'finished', done.reason);
  const link = done.controller_link;
  assert.equal(link.ignored, 1, JSON.stringify(link));
  assert.equal(link.rejected, 1, JSON.stringify(link));
  assert.equal(link.commands, 51);
  const rejected = await stream.next((m) => m.type === 'control_rejected');
  assert.equal(rejected.seq, 10);
  assert.match(rejected.error, /u\[3\]/);
  await stream.close();
});

const cyclone = (id, extra = []) =>
  start(CYCLONE_CONTROLLER, ['--loopback', '--domain', String(DOMAIN), '--session', id, '--timeout', '60', ...extra]);

test('a controller that leaves: the session waits, disconnected; the next one gets the pending request', async () => {
  // The server sees a Cyclone participant leave only when its lease runs out (about 10 s).
  const s = await create({ scenario: scenario(external({ enabled: false }, { timeout: 90 }), 0.001, 0.1), mode: 'fast' });
  const first = cyclone(s.id, ['--answers', '40']);
  assert.equal(await first.wait(70000), 0, first.stderr);
  await waitFor(async () => !(await api(base, 'GET', `/api/sessions/${s.id}`)).body.controller_link.connected,
    40000, 'the server to see the controller leave');
  const waiting = (await api(base, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(waiting.state, 'running');
  assert.ok(waiting.controller_link.commands >= 39 && waiting.controller_link.commands <= 40,
    JSON.stringify(waiting.controller_link));
  // VOLATILE: it gets the pending request only because the server writes it again on matching.
  const second = cyclone(s.id, ['--volatile']);
  assert.equal(await second.wait(70000), 0, second.stderr);
  const done = await finished(s.id);
  assert.equal(done.state, 'finished', done.reason);
  assert.equal(done.controller_link.connects, 2);
  assert.equal(done.controller_link.commands, 101);
  assert.equal(done.controller_link.timeouts, 0);
});

test('the ROS 2 mirrors (rt/amsim/control_request, rt/amsim/control_command) drive a session', async () => {
  const s = await create({ scenario: scenario(external({ enabled: false }), 0.001, 0.1), mode: 'fast' });
  const ctl = cyclone(s.id, ['--ros2']);
  assert.equal(await ctl.wait(70000), 0, ctl.stderr);
  assert.match(ctl.stderr, /answered 101; session .* is finished/);
  const done = await finished(s.id);
  assert.equal(done.state, 'finished', done.reason);
  assert.equal(done.controller_link.commands, 101);
});

test('several DDS sessions at once, each with its own controller, all finish with every command', async () => {
  const n = 3;
  const sessions = [];
  for (let i = 0; i < n; i++) sessions.push(await create({ scenario: scenario(external({ enabled: false }), 0.001, 0.2), mode: 'fast' }));
  const controllers = sessions.map((s) => start(AMSIM, ['controller', '--transport', 'dds', '--dds-domain', String(DOMAIN),
    '--dds-profile', PROFILE, '--session', s.id, '--law', 'smc']));
  for (const c of controllers) assert.equal(await c.wait(90000), 0, c.stderr);
  for (const s of sessions) {
    const done = await finished(s.id);
    assert.equal(done.state, 'finished', done.reason);
    assert.equal(done.controller_link.commands, 201, JSON.stringify(done.controller_link));
    assert.equal(done.controller_link.timeouts, 0);
  }
});

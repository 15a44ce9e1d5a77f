// The version 2 topics (idl/amsim_v2.idl, docs/dds.md "Versions") end to end: `amsim serve`
// with the loopback profile, a paper session over HTTP, read by a Cyclone DDS reader built
// from the v2 IDL (amsim/v2/state, amsim/v2/torque, amsim/v2/vehicle and their ROS 2
// mirrors) next to one built from the v1 IDL: every v2 sample carries 8-element sequences
// equal, bit for bit, to the v1 sample of the same seq, and the vehicle names the
// coordinates (late joiners too); an external-control session's request is on
// amsim/v2/control_request. `--dds-topics v1` / `v2` leave the other version's topics out; a
// bad value is refused naming the option. Every check filters by the test's own
// session id, so other DDS traffic on the machine cannot change a count.
import { test } from 'node:test';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import assert from 'node:assert/strict';
import {
  AMSIM, PROFILE, start, cycloneReader, cycloneReaderV2, bySession, STATE_FIELDS, TORQUE_FIELDS, api, waitFor,
} from './dds_harness.mjs';

// 0.2 s at dt = 1 ms, every step published: 201 samples (step 0 included).
const RUN = { scenario: { preset: 'paper', controller: { type: 'smc' }, dt: 1e-3, duration: 0.2 }, mode: 'fast', dds_hz: 0 };
const PER_SESSION = 201;
const PAPER_NAMES = ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2'];
const PAPER_UNITS = ['m', 'm', 'm', 'rad', 'rad', 'rad', 'rad', 'rad'];

function serve(domain, extra = []) {
  return start(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--workers', '2', '--no-archive',
    '--dds-profile', PROFILE, '--dds-domain', String(domain), ...extra]);
}

async function baseOf(server) {
  await waitFor(() => /listening on 127\.0\.0\.1:\d+/.test(server.stdout), 10000, 'the server');
  return `http://${server.stdout.match(/listening on (127\.0\.0\.1:\d+)/)[1]}`;
}

const matches = (reader) => (reader.stderr.match(/matched 1 writer/g) || []).length;
// The samples of one session on one topic, in arrival order.
const samplesOf = (reader, topic, id) => (bySession(reader.lines().filter((s) => s.topic === topic)).get(id) || []);

async function startSession(base) {
  const r = await api(base, 'POST', '/api/sessions', RUN);
  assert.equal(r.status, 201, JSON.stringify(r.body));
  return r.body.id;
}

// A reader's "matched" line says that it found the server's writer; the writer can find the
// reader a moment later, and until then the server writes nothing on that topic (volatile,
// no reader), so a fast session started in between would reach the reader only in part.
// Probe sessions until one reaches every [reader, topic]: from then on nothing is missed.
async function untilServerWrites(base, streams) {
  const deadline = Date.now() + 20000;
  for (;;) {
    const probe = await startSession(base);
    try {
      await waitFor(() => streams.every(([reader, topic]) => samplesOf(reader, topic, probe).length > 0), 3000,
        `probe ${probe}`);
      return;
    } catch (e) {
      if (Date.now() > deadline) throw new Error(`the server never wrote to every reader: ${e.message}`);
    }
  }
}

// Waits until the session has ended and its DDS counts are final.
async function settled(base, id) {
  let body;
  await waitFor(async () => {
    body = (await api(base, 'GET', `/api/sessions/${id}`)).body;
    return body.state === 'finished' && body.settled === true;
  }, 20000, `${id} finishing and settling`);
  return body.dds;
}

test('a paper session on amsim/v2/* equals its v1 samples bit for bit, with its vehicle', async () => {
  const domain = 161;
  const server = serve(domain, ['--dds-ros2']);
  const readers = [];
  try {
    const base = await baseOf(server);
    const v1 = cycloneReader(domain, ['state', 'torque']);
    const v2 = cycloneReaderV2(domain, ['state', 'torque', 'vehicle', 'ros2-state', 'ros2-torque', 'ros2-vehicle']);
    readers.push(v1, v2);
    // Sample topics are volatile: every reader matches before the session starts.
    await waitFor(() => matches(v1) === 2, 10000, `the v1 reader matching: ${v1.stderr}`);
    await waitFor(() => matches(v2) === 6, 10000, `the v2 reader matching: ${v2.stderr}`);
    const v2Topics = ['amsim/v2/state', 'amsim/v2/torque', 'rt/amsim/v2/state', 'rt/amsim/v2/torque'];
    await untilServerWrites(base, [[v1, 'amsim/state'], [v1, 'amsim/torque'], ...v2Topics.map((t) => [v2, t])]);

    const id = await startSession(base);
    await waitFor(() => ['amsim/state', 'amsim/torque'].every((t) => samplesOf(v1, t, id).length === PER_SESSION) &&
      v2Topics.every((t) => samplesOf(v2, t, id).length === PER_SESSION), 30000,
    `every sample of ${id} on v1 and v2`);

    for (const [role, fields] of [['state', STATE_FIELDS], ['torque', TORQUE_FIELDS]]) {
      const want = new Map(samplesOf(v1, `amsim/${role}`, id).map((s) => [s.seq, s]));
      for (const topic of [`amsim/v2/${role}`, `rt/amsim/v2/${role}`]) {
        samplesOf(v2, topic, id).forEach((s, i) => {
          assert.equal(s.seq, i, `${topic}: ${id} out of order at ${i}`);
          for (const f of fields) {
            if (f !== 't' && f !== 'c_hat') assert.equal(s[f].length, 8, `${topic} seq ${s.seq} ${f}: ${s[f].length} elements`);
            // Printed with %.17g by both readers, which round-trips every double; deepStrictEqual
            // tells -0 from 0. So equal here means the same bits.
            assert.deepStrictEqual(s[f], want.get(s.seq)[f], `${topic} seq ${s.seq} field ${f}`);
          }
        });
      }
    }

    for (const topic of ['amsim/v2/vehicle', 'rt/amsim/v2/vehicle']) {
      await waitFor(() => samplesOf(v2, topic, id).length > 0, 10000, `the vehicle of ${id} on ${topic}`);
      const vehicles = samplesOf(v2, topic, id);
      assert.equal(vehicles.length, 1, `${topic}: once per session: ${JSON.stringify(vehicles)}`);
      assert.deepEqual(vehicles[0].names, PAPER_NAMES);
      assert.deepEqual(vehicles[0].units, PAPER_UNITS);
    }

    // Counted once per sample, though it went out on two versions.
    const dds = await settled(base, id);
    assert.deepEqual([dds.state, dds.torque, dds.dropped, dds.unmatched], [PER_SESSION, PER_SESSION, 0, 0], JSON.stringify(dds));
    // An 8-coordinate session is on v1 too: nothing says it is v2-only.
    assert.doesNotMatch(server.stderr, /dds_v2_only/);

    // The vehicle is transient-local: a reader that joins after the run still learns it.
    const late = cycloneReaderV2(domain, ['vehicle']);
    readers.push(late);
    await waitFor(() => samplesOf(late, 'amsim/v2/vehicle', id).length === 1, 10000, `a late joiner getting the vehicle of ${id}`);
    assert.deepEqual(samplesOf(late, 'amsim/v2/vehicle', id)[0].names, PAPER_NAMES);
  } finally {
    for (const p of readers) await p.stop();
    assert.equal(await server.stop(), 0, server.stderr);
  }
});

// A URDF vehicle of 9 coordinates (models/arm3_pyp.urdf): v2 only, its sequences 9 long
// and equal to what `amsim run` computes for the same scenario, its vehicle named by the
// URDF's joints; the v1 reader, whose types hold 8, never sees the session.
test('a 9-coordinate session is on amsim/v2/* only, with its joint names', async () => {
  const domain = 165;
  const urdf = readFileSync(new URL('../../models/arm3_pyp.urdf', import.meta.url), 'utf8');
  const scenario = { preset: 'paper', model: { urdf_text: urdf }, controller: { type: 'smc' }, dt: 1e-3, duration: 0.2 };
  const server = serve(domain);
  const readers = [];
  const tmp = mkdtempSync(join(tmpdir(), 'amsim-v2-'));
  try {
    const base = await baseOf(server);
    const v1 = cycloneReader(domain, ['state']);
    const v2 = cycloneReaderV2(domain, ['state', 'torque', 'vehicle']);
    readers.push(v1, v2);
    await waitFor(() => matches(v1) === 1, 10000, `the v1 reader matching: ${v1.stderr}`);
    await waitFor(() => matches(v2) === 3, 10000, `the v2 reader matching: ${v2.stderr}`);
    await untilServerWrites(base, [[v1, 'amsim/state'], [v2, 'amsim/v2/state'], [v2, 'amsim/v2/torque']]);
    const r = await api(base, 'POST', '/api/sessions', { scenario, mode: 'fast', dds_hz: 0 });
    assert.equal(r.status, 201, JSON.stringify(r.body));
    const { id } = r.body;
    await waitFor(() => ['amsim/v2/state', 'amsim/v2/torque'].every((t) => samplesOf(v2, t, id).length === PER_SESSION),
      30000, `every sample of ${id} on v2`);
    await waitFor(() => samplesOf(v2, 'amsim/v2/vehicle', id).length === 1, 10000, `the vehicle of ${id}`);
    const [vehicle] = samplesOf(v2, 'amsim/v2/vehicle', id);
    assert.deepEqual(vehicle.names, ['x', 'y', 'z', 'phi', 'theta', 'psi', 'shoulder_pitch', 'wrist_yaw', 'wrist_pitch']);
    assert.deepEqual(vehicle.units, ['m', 'm', 'm', 'rad', 'rad', 'rad', 'rad', 'rad', 'rad']);

    // The same scenario in the CLI: its CSV holds every sample's doubles exactly.
    const file = join(tmp, 'scenario.json');
    writeFileSync(file, JSON.stringify(scenario));
    const csv = join(tmp, 'run.csv');
    const run = spawnSync(AMSIM, ['run', '--scenario', file, '--out', csv], { encoding: 'utf8', timeout: 60000 });
    assert.equal(run.status, 0, run.stderr);
    const [header, ...rows] = readFileSync(csv, 'utf8').trim().split('\n');
    const columns = header.split(',');
    const column = (name) => columns.indexOf(name);
    assert.notEqual(column('wrist_pitch [rad]'), -1, header);
    const states = samplesOf(v2, 'amsim/v2/state', id);
    states.forEach((s, k) => {
      assert.equal(s.xi.length, 9, `seq ${s.seq}: ${s.xi.length} elements`);
      const row = rows[s.seq].split(',').map(Number);
      vehicle.names.forEach((name, i) => {
        const unit = vehicle.units[i];
        assert.equal(s.xi[i], row[column(`${name} [${unit}]`)], `seq ${s.seq} xi.${name}`);
      });
      assert.equal(s.seq, k);
    });
    for (const s of samplesOf(v2, 'amsim/v2/torque', id)) assert.equal(s.u.length, 9);

    await settled(base, id);
    assert.equal(v1.lines().filter((s) => s.session_id === id).length, 0, 'a v1 reader got a 9-coordinate sample');
    assert.match(server.stderr, /dds_v2_only/);
  } finally {
    for (const p of readers) await p.stop();
    assert.equal(await server.stop(), 0, server.stderr);
    rmSync(tmp, { recursive: true, force: true });
  }
});

test('--dds-topics v1 and v2 leave the other version out', async () => {
  for (const [version, domain] of [['v1', 162], ['v2', 163]]) {
    const server = serve(domain, ['--dds-topics', version]);
    const readers = [];
    try {
      const base = await baseOf(server);
      const v1 = cycloneReader(domain, ['state']);
      const v2 = cycloneReaderV2(domain, ['state', 'vehicle']);
      readers.push(v1, v2);
      const [on, off] = version === 'v1' ? [v1, v2] : [v2, v1];
      const onTopic = version === 'v1' ? 'amsim/state' : 'amsim/v2/state';
      await waitFor(() => matches(on) === (version === 'v1' ? 1 : 2), 10000, `the ${version} reader matching: ${on.stderr}`);
      await untilServerWrites(base, [[on, onTopic]]);
      const id = await startSession(base);
      await waitFor(() => samplesOf(on, onTopic, id).length === PER_SESSION, 30000, `every sample of ${id} on ${onTopic}`);
      const dds = await settled(base, id);
      // Only the state topic of the chosen version has a reader: torque is unmatched.
      assert.deepEqual([dds.state, dds.unmatched, dds.dropped], [PER_SESSION, PER_SESSION, 0], JSON.stringify(dds));
      // By now the other reader would have matched the server's writer, were there one.
      assert.equal(matches(off), 0, `${version}: the other version's reader matched: ${off.stderr}`);
      assert.equal(off.lines().filter((s) => s.session_id === id).length, 0);
      assert.match(server.stderr, new RegExp(`"?topics"?[=:]"?${version}`));
    } finally {
      for (const p of readers) await p.stop();
      assert.equal(await server.stop(), 0, server.stderr);
    }
  }
});

// amsim controller reads both request versions and answers each on its own: it drives an
// 8-coordinate session on a server that has only v1 and on one that has only v2.
test('amsim controller --transport dds drives a session on a v1-only and on a v2-only server', async () => {
  for (const [version, domain] of [['v1', 165], ['v2', 166]]) {
    const server = serve(domain, ['--dds-topics', version]);
    try {
      const base = await baseOf(server);
      const created = await api(base, 'POST', '/api/sessions', {
        scenario: { preset: 'paper', dt: 1e-3, duration: 0.1,
          controller: { type: 'external', external: { transport: 'dds', timeout: 30 }, observer: { enabled: false } } },
        mode: 'fast',
      });
      assert.equal(created.status, 201, JSON.stringify(created.body));
      const { id } = created.body;
      const ctl = start(AMSIM, ['controller', '--transport', 'dds', '--dds-domain', String(domain),
        '--dds-profile', PROFILE, '--session', id, '--law', 'smc']);
      assert.equal(await ctl.wait(60000), 0, `${version}: ${ctl.stderr}`);
      const done = (await api(base, 'GET', `/api/sessions/${id}`)).body;
      assert.equal(done.state, 'finished', `${version}: ${done.reason}`);
      assert.equal(done.controller_link.commands, 101, `${version}: ${JSON.stringify(done.controller_link)}`);
      assert.equal(done.controller_link.ignored, 0);
    } finally {
      assert.equal(await server.stop(), 0, server.stderr);
    }
  }
});

test('an external-control session\'s pending request reaches a late v2 reader with 8 and 64 elements', async () => {
  const domain = 164;
  const server = serve(domain);
  const readers = [];
  try {
    const base = await baseOf(server);
    // Lockstep: the session waits at its first instant for a command nobody sends.
    const created = await api(base, 'POST', '/api/sessions', {
      scenario: { preset: 'paper', dt: 1e-3, duration: 0.2,
        controller: { type: 'external', external: { transport: 'dds', timeout: 30 }, observer: { enabled: false } } },
      mode: 'fast',
    });
    assert.equal(created.status, 201, JSON.stringify(created.body));
    const { id } = created.body;
    const v2 = cycloneReaderV2(domain, ['control_request']);
    readers.push(v2);
    await waitFor(() => samplesOf(v2, 'amsim/v2/control_request', id).length > 0, 15000, `the pending request of ${id}`);
    const [r] = samplesOf(v2, 'amsim/v2/control_request', id);
    assert.equal(r.seq, 0);
    assert.equal(r.Ts, 1e-3);
    for (const f of ['xi', 'xi_dot', 'xi_ref', 'xi_ref_dot', 'xi_ref_ddot', 'e', 'e_dot', 'C0_xidot', 'G0'])
      assert.equal(r[f].length, 8, `${f}: ${r[f].length} elements`);
    assert.equal(r.M0.length, 64);
    // e is xi - xi_ref, computed once in double on the server: the same bits here.
    r.e.forEach((e, i) => assert.equal(e, r.xi[i] - r.xi_ref[i], `e[${i}]`));
    // M0 row-major and symmetric, with a positive diagonal (an inertia matrix).
    for (let i = 0; i < 8; ++i) {
      assert.ok(r.M0[9 * i] > 0, `M0[${i}][${i}] = ${r.M0[9 * i]}`);
      for (let j = 0; j < 8; ++j) assert.ok(Math.abs(r.M0[8 * i + j] - r.M0[8 * j + i]) < 1e-9, `M0 symmetric at ${i},${j}`);
    }
    assert.equal((await api(base, 'POST', `/api/sessions/${id}/stop`)).status, 200);
  } finally {
    for (const p of readers) await p.stop();
    assert.equal(await server.stop(), 0, server.stderr);
  }
});

test('serve refuses a bad --dds-topics, naming the option and its values', () => {
  const r = spawnSync(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--no-archive', '--dds-topics', 'v3'],
    { encoding: 'utf8', timeout: 20000 });
  assert.notEqual(r.status, 0, `stdout: ${r.stdout} stderr: ${r.stderr}`);
  assert.match(r.stderr, /--dds-topics/);
  assert.match(r.stderr, /v1.*v2.*both/);
  assert.doesNotMatch(r.stdout, /listening on/);
});

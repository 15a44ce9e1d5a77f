// End to end, as a user would (docs/dds.md): `amsim serve` with the loopback profile and the
// ROS 2 mirror, two sessions started over HTTP, their samples read with `amsim dds-echo` and
// with the Cyclone DDS reader, and compared with GET /api/sessions/{id}/samples.
import { test } from 'node:test';
import { spawnSync } from 'node:child_process';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import {
  AMSIM, PROFILE, start, ddsEcho, cycloneReader, bySession, STATE_FIELDS, TORQUE_FIELDS, api, waitFor,
} from './dds_harness.mjs';


test('a session started over HTTP reaches dds-echo and Cyclone DDS with the HTTP API payload', async () => {
  const domain = 121;
  // Both runs take 200 steps (201 samples with step 0), every step published; ANFTSMC's
  // printed gains need dt <= 1e-4 s.
  const runs = [{ controller: 'anftsmc', dt: 1e-4, duration: 0.02 }, { controller: 'smc', dt: 1e-3, duration: 0.2 }];
  const perSession = 201;
  const server = start(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--workers', '2', '--no-archive',
    '--dds-profile', PROFILE, '--dds-domain', String(domain), '--dds-ros2']);
  const readers = [];
  try {
    await waitFor(() => /listening on 127\.0\.0\.1:\d+/.test(server.stdout), 10000, 'the server');
    const base = `http://${server.stdout.match(/listening on (127\.0\.0\.1:\d+)/)[1]}`;

    const echoState = ddsEcho(domain, 'state', ['--count', String(2 * perSession), '--timeout', '40']);
    const echoTorque = ddsEcho(domain, 'torque', ['--count', String(2 * perSession), '--timeout', '40']);
    const cyclone = cycloneReader(domain, ['state', 'torque', 'ros2-state', 'ros2-torque'],
      ['--count', String(8 * perSession), '--timeout', '40']);
    readers.push(echoState, echoTorque, cyclone);
    // The server's writers exist from startup: wait until every reader has matched them,
    // since sample topics are volatile (a reader that matches late misses the start).
    await echoState.waitStderr(/matched 1 writer/);
    await echoTorque.waitStderr(/matched 1 writer/);
    await waitFor(() => (cyclone.stderr.match(/matched 1 writer/g) || []).length === 4, 10000,
      `Cyclone matching 4 topics: ${cyclone.stderr}`);

    const ids = [];
    for (const { controller, dt, duration } of runs) {
      const r = await api(base, 'POST', '/api/sessions', {
        scenario: { preset: 'paper', controller: { type: controller }, dt, duration },
        mode: 'fast', dds_hz: 0, history_hz: 1 / dt,
      });
      assert.equal(r.status, 201, JSON.stringify(r.body));
      ids.push(r.body.id);
    }
    for (const p of readers) assert.equal(await p.wait(45000), 0, p.stderr);

    const streams = {
      'dds-echo amsim/state': [echoState.lines(), STATE_FIELDS],
      'dds-echo amsim/torque': [echoTorque.lines(), TORQUE_FIELDS],
    };
    for (const topic of ['amsim/state', 'amsim/torque', 'rt/amsim/state', 'rt/amsim/torque']) {
      streams[`cyclone ${topic}`] = [cyclone.lines().filter((s) => s.topic === topic),
        topic.endsWith('state') ? STATE_FIELDS : TORQUE_FIELDS];
    }
    for (const id of ids) {
      const session = await api(base, 'GET', `/api/sessions/${id}`);
      assert.equal(session.body.state, 'finished');
      const { dds } = session.body;
      assert.equal(dds.state, perSession, JSON.stringify(dds));
      assert.equal(dds.torque, perSession);
      assert.equal(dds.dropped, 0);
      assert.ok(dds.events >= 2, JSON.stringify(dds));

      const http = await api(base, 'GET', `/api/sessions/${id}/samples`);
      assert.equal(http.status, 200);
      const httpSamples = Array.isArray(http.body) ? http.body : http.body.samples;
      const byStep = new Map(httpSamples.map((s) => [s.step, s]));
      assert.equal(byStep.size, perSession);
      for (const [name, [samples, fields]] of Object.entries(streams)) {
        const list = bySession(samples).get(id) || [];
        assert.equal(list.length, perSession, `${name}: ${id} got ${list.length}`);
        list.forEach((s, i) => {
          assert.equal(s.seq, i, `${name}: ${id} out of order at ${i}`);
          const want = byStep.get(s.seq);
          for (const f of fields) assert.deepEqual(s[f], want[f], `${name}: ${id} step ${s.seq} field ${f}`);
        });
      }
    }

    // A late joiner learns both sessions and how they ended.
    const late = ddsEcho(domain, 'session', ['--session', ids[0], '--timeout', '3']);
    readers.push(late);
    assert.equal(await late.wait(10000), 0, late.stderr);
    const events = late.lines();
    assert.ok(events.length >= 2, late.stdout);
    const last = events[events.length - 1];
    assert.equal(last.state, 'finished');
    assert.equal(last.controller, 'anftsmc');
    assert.ok(last.metrics && last.metrics.rms, JSON.stringify(last));
  } finally {
    for (const p of readers) await p.stop();
    assert.equal(await server.stop(), 0, server.stderr);
  }
});

test('a sample topic with no reader is not written (counted as unmatched); a reader that joins gets every later sample', async () => {
  const domain = 122;
  const server = start(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--workers', '2', '--no-archive',
    '--dds-profile', PROFILE, '--dds-domain', String(domain)]);
  const readers = [];
  // 0.1 s at dt = 1 ms, every step published: 101 samples (step 0 included) per topic.
  const run = { scenario: { preset: 'paper', controller: { type: 'smc' }, dt: 1e-3, duration: 0.1 }, mode: 'fast', dds_hz: 0 };
  const perSession = 101;
  // A finished session's counts are final once its description says `settled` (the bus
  // has written or dropped everything the session queued; `dds.pending` is 0 then).
  const finished = async (base, id) => {
    let body;
    await waitFor(async () => {
      body = (await api(base, 'GET', `/api/sessions/${id}`)).body;
      return body.state === 'finished' && body.settled === true;
    }, 20000, `${id} finishing and settling`);
    assert.equal(body.dds.pending, 0, JSON.stringify(body.dds));
    return body.dds;
  };
  try {
    await waitFor(() => /listening on 127\.0\.0\.1:\d+/.test(server.stdout), 10000, 'the server');
    const base = `http://${server.stdout.match(/listening on (127\.0\.0\.1:\d+)/)[1]}`;

    const alone = await api(base, 'POST', '/api/sessions', run);
    assert.equal(alone.status, 201, JSON.stringify(alone.body));
    const unread = await finished(base, alone.body.id);
    assert.deepEqual([unread.state, unread.torque, unread.dropped], [0, 0, 0], JSON.stringify(unread));
    assert.equal(unread.unmatched, 2 * perSession, JSON.stringify(unread));

    // A reader of amsim/state only: state samples are written from then on, torque ones not.
    const echo = ddsEcho(domain, 'state', ['--count', String(perSession), '--timeout', '30']);
    readers.push(echo);
    await echo.waitStderr(/matched 1 writer/);
    const read = await api(base, 'POST', '/api/sessions', run);
    assert.equal(read.status, 201, JSON.stringify(read.body));
    const counts = await finished(base, read.body.id);
    assert.equal(await echo.wait(35000), 0, echo.stderr);
    assert.deepEqual([counts.state, counts.torque, counts.unmatched, counts.dropped], [perSession, 0, perSession, 0],
      JSON.stringify(counts));
    const got = bySession(echo.lines()).get(read.body.id) || [];
    assert.deepEqual(got.map((s) => s.seq), Array.from({ length: perSession }, (_, i) => i));

    const stats = (await api(base, 'GET', '/api/stats')).body;
    assert.equal(stats.dds.unmatched, 3 * perSession, JSON.stringify(stats.dds));
  } finally {
    for (const p of readers) await p.stop();
    assert.equal(await server.stop(), 0, server.stderr);
  }
});

test('a session that ends has its sample instances disposed (dds-echo sees NOT_ALIVE_DISPOSED after the last sample); its events stay for late joiners', async () => {
  const domain = 123;
  // With the archive on (the default), in a temporary data dir.
  const dataDir = mkdtempSync(join(tmpdir(), 'amsim-dds-dispose-'));
  const server = start(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--workers', '2', '--data-dir', dataDir,
    '--dds-profile', PROFILE, '--dds-domain', String(domain)]);
  const readers = [];
  try {
    await waitFor(() => /listening on 127\.0\.0\.1:\d+/.test(server.stdout), 10000, 'the server');
    const base = `http://${server.stdout.match(/listening on (127\.0\.0\.1:\d+)/)[1]}`;
    // Cyclone DDS is left out here: Fast DDS 2.9 names a disposed instance by its key hash
    // only, which for a string key is an MD5 that Cyclone cannot map back (docs/dds.md).
    const echoes = { 'amsim/state': ddsEcho(domain, 'state', ['--disposals', '--timeout', '60']),
      'amsim/session': ddsEcho(domain, 'session', ['--disposals', '--timeout', '60']) };
    readers.push(...Object.values(echoes));
    for (const echo of Object.values(echoes)) await echo.waitStderr(/matched 1 writer/);
    const disposed = (id, topic) => echoes[topic].lines().some((l) => l.instance_state === 'disposed' && l.session_id === id);
    const run = { scenario: { preset: 'paper', controller: { type: 'smc' }, dt: 1e-3, duration: 0.05 }, mode: 'fast', dds_hz: 0 };
    const ids = [];
    for (let i = 0; i < 3; ++i) {
      const created = await api(base, 'POST', '/api/sessions', run);
      assert.equal(created.status, 201, JSON.stringify(created.body));
      ids.push(created.body.id);
    }
    for (const id of ids) {
      await waitFor(() => disposed(id, 'amsim/state'), 20000, `the dispose of ${id} on amsim/state`);
      // Every sample arrived before the dispose...
      const lines = echoes['amsim/state'].lines().filter((l) => l.session_id === id);
      assert.deepEqual(lines.map((l) => l.seq ?? 'disposed'), [...Array.from({ length: 51 }, (_, i) => i), 'disposed']);
      // The event is on another topic and reader: it may come after the state's dispose.
      const eventsOf = () => echoes['amsim/session'].lines().filter((l) => l.session_id === id);
      await waitFor(() => eventsOf().some((l) => l.state === 'finished'), 20000, `the finished event of ${id} on amsim/session`);
      assert.deepEqual(eventsOf().map((l) => l.state ?? l.instance_state), ['running', 'finished']);
      // ...and the counts are final once the description says so.
      let body;
      await waitFor(async () => (body = (await api(base, 'GET', `/api/sessions/${id}`)).body).settled === true, 20000, `${id} settled`);
      assert.deepEqual([body.dds.state, body.dds.torque, body.dds.unmatched, body.dds.pending], [51, 0, 51, 0], JSON.stringify(body.dds));
      assert.equal(body.archive.state, 'complete', JSON.stringify(body.archive));
      // The archive's copy of the run carries the same final counts.
      const exported = (await api(base, 'GET', `/api/sessions/${id}/export`)).body;
      assert.deepEqual(exported.run.dds, body.dds, JSON.stringify(exported.run));
    }
    // A running session is not disposed; stopping it is its end.
    const live = await api(base, 'POST', '/api/sessions', { ...run, scenario: { ...run.scenario, duration: 600 }, mode: 'realtime' });
    assert.equal(live.status, 201, JSON.stringify(live.body));
    await waitFor(() => echoes['amsim/state'].lines().some((l) => l.session_id === live.body.id && l.seq > 10), 20000, 'samples of the live session');
    assert.equal(disposed(live.body.id, 'amsim/state'), false);
    assert.equal((await api(base, 'POST', `/api/sessions/${live.body.id}/stop`)).status, 200);
    await waitFor(() => disposed(live.body.id, 'amsim/state'), 20000, 'the dispose of the stopped session');
    // A late joiner of amsim/session still learns how the ended sessions ended.
    const late = ddsEcho(domain, 'session', ['--timeout', '3']);
    readers.push(late);
    assert.equal(await late.wait(10000), 0, late.stderr);
    const known = new Set(late.lines().filter((l) => l.state === 'finished').map((l) => l.session_id));
    for (const id of ids) assert.equal(known.has(id), true, late.stdout);
  } finally {
    for (const p of readers) await p.stop();
    assert.equal(await server.stop(), 0, server.stderr);
    rmSync(dataDir, { recursive: true, force: true });
  }
});

test('a DDS profile that cannot be loaded stops serve at start, naming the file and the way out', () => {
  const dir = mkdtempSync(join(tmpdir(), 'amsim-bad-profile-'));
  try {
    const bad = join(dir, 'profile.xml');
    writeFileSync(bad, '<profiles><participant profile_name="x" is_default_profile="true"><rtps><unknown_tag/>');
    const r = spawnSync(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--no-archive', '--dds-profile', bad,
      '--dds-domain', '122'], { encoding: 'utf8', timeout: 20000 });
    assert.equal(r.status, 2, `stdout: ${r.stdout} stderr: ${r.stderr}`);
    assert.ok(r.stderr.includes(`DDS profile '${bad}' could not be loaded`), r.stderr);
    assert.match(r.stderr, /--no-dds/);
    assert.doesNotMatch(r.stdout, /listening on/);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});

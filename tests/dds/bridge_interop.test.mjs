// DdsBridge against readers in other processes and of another vendor, on loopback:
// every sample of several concurrent sessions arrives in order with the payload that was
// published (Fast DDS `amsim dds-echo`, Cyclone DDS on amsim/* and on the ROS 2 mirror
// topics), a late joiner on amsim/session sees every session's events, and shutdown leaves
// no shared-memory segments behind. Each test has its own DDS domain.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import {
  AMSIM, PUBLISHER, PROFILE, start, ddsEcho, cycloneReader, shmSegments, bySession,
  STATE_FIELDS, TORQUE_FIELDS,
} from './dds_harness.mjs';

const SHM_PROFILE = new URL('./profiles/loopback_shm.xml', import.meta.url).pathname;
const SESSIONS = 3;
const SAMPLES = 2000;

function readExpected(path) {
  const expected = new Map();
  for (const line of readFileSync(path, 'utf8').split('\n')) {
    if (!line) continue;
    const s = JSON.parse(line);
    expected.set(`${s.session_id}/${s.seq}`, s);
  }
  return expected;
}

// Every session complete, in order (seq 0..n-1), each field equal to what was published.
function checkStream(name, samples, expected, fields, sessions, n) {
  const groups = bySession(samples);
  assert.equal(groups.size, sessions, `${name}: sessions seen: ${[...groups.keys()]}`);
  for (const [id, list] of groups) {
    assert.equal(list.length, n, `${name}: ${id} got ${list.length} of ${n} samples`);
    list.forEach((s, i) => {
      assert.equal(s.seq, i, `${name}: ${id} sample ${i} has seq ${s.seq} (out of order or lost)`);
      const want = expected.get(`${id}/${s.seq}`);
      for (const f of fields) assert.deepEqual(s[f], want[f], `${name}: ${id}/${s.seq} field ${f}`);
    });
  }
}

test('Fast DDS and Cyclone DDS readers receive every sample in order; late joiner sees events', async () => {
  const domain = 111;
  const dir = mkdtempSync(join(tmpdir(), 'amsim-dds-'));
  const expectPath = join(dir, 'expected.jsonl');
  const total = SESSIONS * SAMPLES;
  const echoState = ddsEcho(domain, 'state', ['--count', String(total), '--timeout', '60']);
  const echoTorque = ddsEcho(domain, 'torque', ['--count', String(total), '--timeout', '60']);
  const cyclone = cycloneReader(domain, ['state', 'torque', 'ros2-state', 'ros2-torque'],
    ['--count', String(4 * total), '--timeout', '60']);
  const publisher = start(PUBLISHER, ['--domain', String(domain), '--profile', PROFILE, '--ros2',
    '--sessions', String(SESSIONS), '--samples', String(SAMPLES), '--readers', '2',
    '--ros2-readers', '1', '--expect', expectPath]);
  try {
    await publisher.waitStderr(/publisher: done/, 40000);
    assert.equal(await echoState.wait(30000), 0, echoState.stderr);
    assert.equal(await echoTorque.wait(30000), 0, echoTorque.stderr);
    assert.equal(await cyclone.wait(30000), 0, cyclone.stderr);

    const expected = readExpected(expectPath);
    assert.equal(expected.size, total);
    checkStream('dds-echo state', echoState.lines(), expected, STATE_FIELDS, SESSIONS, SAMPLES);
    checkStream('dds-echo torque', echoTorque.lines(), expected, TORQUE_FIELDS, SESSIONS, SAMPLES);
    const byTopic = (t) => cyclone.lines().filter((s) => s.topic === t);
    checkStream('cyclone amsim/state', byTopic('amsim/state'), expected, STATE_FIELDS, SESSIONS, SAMPLES);
    checkStream('cyclone amsim/torque', byTopic('amsim/torque'), expected, TORQUE_FIELDS, SESSIONS, SAMPLES);
    checkStream('cyclone rt/amsim/state', byTopic('rt/amsim/state'), expected, STATE_FIELDS, SESSIONS, SAMPLES);
    checkStream('cyclone rt/amsim/torque', byTopic('rt/amsim/torque'), expected, TORQUE_FIELDS, SESSIONS, SAMPLES);

    // Late joiners (the publishing is over): transient-local history on amsim/session.
    const lateFast = ddsEcho(domain, 'session', ['--count', String(2 * SESSIONS), '--timeout', '15']);
    const lateCyclone = cycloneReader(domain, ['session'], ['--count', String(2 * SESSIONS), '--timeout', '15']);
    assert.equal(await lateFast.wait(20000), 0, lateFast.stderr);
    assert.equal(await lateCyclone.wait(20000), 0, lateCyclone.stderr);
    for (const [name, events] of [['dds-echo', lateFast.lines()], ['cyclone', lateCyclone.lines()]]) {
      const groups = bySession(events);
      assert.equal(groups.size, SESSIONS, `${name} late joiner saw ${[...groups.keys()]}`);
      for (const [id, list] of groups) {
        assert.deepEqual(list.map((e) => e.state), ['running', 'finished'], `${name} ${id}`);
        assert.deepEqual(list.map((e) => e.seq), [0, 1]);
        assert.equal(list[0].controller, 'anftsmc');
      }
    }
    const finished = bySession(lateFast.lines()).get('test-0')[1];
    assert.deepEqual(finished.metrics, { rms: { x: 0.125 } });
    assert.equal(bySession(lateCyclone.lines()).get('test-0')[1].metrics_json, '{"rms":{"x":0.125}}');
  } finally {
    // Exit status 0 also means: every sample written, none dropped, all acknowledged.
    const code = await publisher.stop();
    for (const p of [echoState, echoTorque, cyclone]) await p.stop();
    assert.equal(code, 0, publisher.stderr);
  }
});

test('shared memory: segments are used, and none are left after a clean shutdown', async () => {
  const domain = 112;
  const before = shmSegments();
  const echo = start(AMSIM,
    ['dds-echo', '--topic', 'state', '--domain', String(domain), '--profile', SHM_PROFILE,
      '--count', '400', '--timeout', '30']);
  const publisher = start(PUBLISHER, ['--domain', String(domain), '--profile', SHM_PROFILE,
    '--sessions', '2', '--samples', '200', '--readers', '1', '--torque-readers', '0']);
  try {
    await publisher.waitStderr(/publisher: done/, 30000);
    const during = [...shmSegments()].filter((f) => !before.has(f));
    assert.ok(during.length > 0, 'the SHM transport created no segments, so this test would prove nothing');
    assert.equal(await echo.wait(20000), 0, echo.stderr);
    assert.equal(echo.lines().length, 400);
  } finally {
    assert.equal(await publisher.stop(), 0, publisher.stderr);
    await echo.stop();
  }
  const left = [...shmSegments()].filter((f) => !before.has(f));
  assert.deepEqual(left, [], `left in /dev/shm: ${left}`);
});

test('too little /dev/shm: the bridge falls back to UDP only and still delivers', async () => {
  const domain = 113;
  const before = shmSegments();
  const echo = ddsEcho(domain, 'state', ['--count', '100', '--timeout', '30']);
  // Pretend /dev/shm is nearly full: demand more free space than any machine has.
  const publisher = start(PUBLISHER, ['--domain', String(domain), '--profile', SHM_PROFILE,
    '--sessions', '1', '--samples', '100', '--readers', '1', '--torque-readers', '0'], { AMSIM_DDS_SHM_MIN_FREE: String(2 ** 62) });
  try {
    await publisher.waitStderr(/publisher: done/, 30000);
    assert.match(publisher.stderr, /using UDP only/);
    assert.equal(await echo.wait(20000), 0, echo.stderr);
    assert.equal(echo.lines().length, 100);
    // dds-echo uses the UDP-only loopback profile, so any new segment would be the publisher's.
    const created = [...shmSegments()].filter((f) => !before.has(f));
    assert.deepEqual(created, [], `shared-memory files created despite the fallback: ${created}`);
  } finally {
    assert.equal(await publisher.stop(), 0, publisher.stderr);
    await echo.stop();
  }
});

// Telemetry fan-out: one session streamed to many clients spread over several I/O threads
// (each thread batches the wakes of its clients). Every client must get every frame of its
// rate, in order, and clients that come and go during the fan-out must not cost the others
// a frame. Timing is left to bench/load/load.mjs fanout; the bounds here are generous.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, api, createSession, openSocket, waitFor, waitForState } from './harness.mjs';

let server;
// Three I/O threads, so that consecutive connections land on different threads.
before(async () => { server = await startServer(['--io-threads', '3', '--client-queue', '256']); });
after(async () => { await server.stop(); });

const scenario = { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: null };
const samplesOf = (sock) => sock.messages.filter((m) => m.type === 'sample');

// Frames of one client are consecutive: one decimation interval apart, nothing missing.
function assertConsecutive(frames, interval, who) {
  for (let i = 1; i < frames.length; i++) {
    const gap = frames[i].step - frames[i - 1].step;
    assert.equal(gap, interval, `${who}: step ${frames[i - 1].step} -> ${frames[i].step}`);
  }
}

test('a hundred and fifty clients on one session each get every frame, in order', async () => {
  const s = await createSession(server, { scenario });
  const clients = [];
  for (let i = 0; i < 150; i++) clients.push(await openSocket(server, `/api/sessions/${s.id}/stream?hz=60`));
  await waitFor(() => clients.every((c) => samplesOf(c).length >= 40), 30000, '40 frames on every client');
  // 60 Hz of a 1 kHz session is every 17th step (the nearest whole number of steps).
  const interval = samplesOf(clients[0])[1].step - samplesOf(clients[0])[0].step;
  assert.equal(interval, 17);
  clients.forEach((c, i) => {
    assert.deepEqual(c.messages.filter((m) => m.type === 'lost'), [], `client ${i} lost frames`);
    assertConsecutive(samplesOf(c), interval, `client ${i}`);
  });
  // They all watch the same session: the frame for a step is the same text for everyone.
  const step = samplesOf(clients[0])[5].step;
  const reference = JSON.stringify(samplesOf(clients[0]).find((f) => f.step === step), (k, v) => (k === '_received' ? undefined : v));
  for (const c of clients) {
    const f = samplesOf(c).find((m) => m.step === step);
    if (f) assert.equal(JSON.stringify(f, (k, v) => (k === '_received' ? undefined : v)), reference);
  }
  const stats = (await api(server, 'GET', '/api/stats')).body;
  assert.equal(stats.clients, 150);
  assert.equal(stats.frames_dropped, 0);
  await Promise.all(clients.map((c) => c.close()));
  await waitFor(async () => (await api(server, 'GET', '/api/stats')).body.clients === 0, 10000, 'the clients to be counted out');
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('clients that vanish or arrive during the fan-out cost the others nothing', async () => {
  const s = await createSession(server, { scenario });
  const stay = [];
  for (let i = 0; i < 30; i++) stay.push(await openSocket(server, `/api/sessions/${s.id}/stream?hz=60`));
  await waitFor(() => stay.every((c) => samplesOf(c).length >= 5), 20000, 'the first frames');
  // Churn: sockets dropped without a close handshake while frames are on their way to
  // them (their wakes find them gone), and new ones opened, a few times over.
  for (let round = 0; round < 5; round++) {
    const churn = [];
    for (let i = 0; i < 20; i++) churn.push(await openSocket(server, `/api/sessions/${s.id}/stream?hz=250`));
    await waitFor(() => churn.every((c) => samplesOf(c).length >= 3), 20000, `round ${round}: frames on the new clients`);
    for (const c of churn) c.ws.terminate();
  }
  const before = stay.map((c) => samplesOf(c).length);
  await waitFor(() => stay.every((c, i) => samplesOf(c).length >= before[i] + 20), 20000,
                `20 more frames on every client (had ${before.join(',')})`)
    .catch((e) => { throw new Error(`${e.message}; now ${stay.map((c) => samplesOf(c).length).join(',')}`); });
  stay.forEach((c, i) => {
    assert.deepEqual(c.messages.filter((m) => m.type === 'lost'), [], `client ${i} lost frames`);
    assertConsecutive(samplesOf(c), 17, `client ${i}`);
  });
  await waitFor(async () => (await api(server, 'GET', '/api/stats')).body.clients === 30, 10000, 'the vanished clients to be counted out');
  const info = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(info.state, 'running');
  await Promise.all(stay.map((c) => c.close()));
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

// A client that stopped reading for a while (its frames queued in its channel and in the
// kernel's socket buffers) must drain that backlog faster than new frames arrive once it
// reads again, whatever the write path does to coalesce (a TCP_CORK over a backlog was
// tried and dropped: on loopback it sometimes held the catch-up for 2 s instead of 0.3 s).
test('a client that paused catches up with the live stream once it reads again', async () => {
  // A queue of 4 s at 1 kHz, so the backlog is not simply dropped (drop-oldest bounds how
  // far behind a client can be, which would hide a slow drain).
  const big = await startServer(['--client-queue', '4096', '--no-archive']);
  const s = await createSession(big, { scenario });
  const c = await openSocket(big, `/api/sessions/${s.id}/stream?hz=1000`);
  await waitFor(() => samplesOf(c).length >= 10, 10000, 'the first frames');
  c.ws._socket.pause();
  await new Promise((r) => setTimeout(r, 3000));
  c.ws._socket.resume();
  try {
    await waitFor(async () => {
      const info = (await api(big, 'GET', `/api/sessions/${s.id}`)).body;
      return info.t - samplesOf(c).at(-1).t < 0.3;
    }, 15000, 'the client to be within 0.3 s of the session');
    assert.deepEqual(c.messages.filter((m) => m.type === 'lost'), [], 'nothing lost');
    assertConsecutive(samplesOf(c), 1, 'the paused client');
    await c.close();
  } finally {
    await big.stop();
  }
});

// The I/O threads carry telemetry; the API's handlers run on a pool of their own, so a long
// request (here the export of a 20 s run archived at every step: tens of MB of JSON) does
// not hold up the frames of clients on the same I/O thread (one thread here, so all of them).
test('a long HTTP request does not hold up telemetry on its I/O thread', async () => {
  const one = await startServer(['--io-threads', '1', '--archive-hz', '0']);
  try {
    const done = await createSession(one, { scenario: { ...scenario, duration: 20 }, mode: 'fast' });
    await waitForState(one, done.id, ['finished'], 60000);
    const live = await createSession(one, { scenario });
    const c = await openSocket(one, `/api/sessions/${live.id}/stream?hz=60`);
    await waitFor(() => samplesOf(c).length >= 10, 10000, 'the first frames');
    const from = samplesOf(c).length;
    const t0 = performance.now();
    const r = await fetch(`${one.base}/api/sessions/${done.id}/export`);
    assert.equal(r.status, 200);
    await r.text();
    const exportMs = performance.now() - t0;
    await waitFor(() => samplesOf(c).length >= from + 10, 10000, 'frames after the export');
    const frames = samplesOf(c).slice(from - 1);
    let maxGap = 0;
    for (let i = 1; i < frames.length; i++) maxGap = Math.max(maxGap, frames[i]._received - frames[i - 1]._received);
    // Frames are 17 ms apart; inline, the export would stop them for its whole duration.
    assert.ok(maxGap < Math.max(250, exportMs / 2), `a ${maxGap.toFixed(0)} ms gap in telemetry during a ${exportMs.toFixed(0)} ms export`);
    await c.close();
  } finally {
    await one.stop();
  }
});

// The Foxglove WebSocket endpoint /foxglove, driven by @foxglove/ws-protocol's
// FoxgloveClient: handshake and serverInfo, advertised channels whose schemas are JSON
// Schema that Lichtblick accepts, decoded state/control/tf/scene messages, Time on the sim
// clock, gains as parameters, slow clients, sessions coming and going, and the token.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import Ajv2020 from 'ajv/dist/2020.js';
import { startServer, api, createSession, upgradeStatus, waitFor, tempDataDir } from './harness.mjs';
import { openFoxglove } from './foxglove_client.mjs';

let server;
before(async () => { server = await startServer(['--stall-timeout', '3', '--client-queue', '64']); });
after(async () => { await server.stop(); });

// The paper's scenario (ANFTSMC, dt = 1e-4 s), run until stopped.
const scenario = { preset: 'paper', duration: null };
const TOPICS = ['state', 'control', 'events', 'scene', 'reference_path'];

// Lichtblick's reading of a JSON Schema (parseJsonSchema.ts): every object is typed and has
// properties; leaves are boolean, string, number or integer; no null type, no type union.
function checkLichtblickRules(schema, where = '$') {
  assert.equal(typeof schema.type, 'string', `${where}: type must be one string (no unions)`);
  assert.notEqual(schema.type, 'null', `${where}: no null types`);
  if (schema.type === 'object') {
    assert.equal(typeof schema.properties, 'object', `${where}: an object needs properties`);
    for (const [k, v] of Object.entries(schema.properties)) checkLichtblickRules(v, `${where}.${k}`);
  } else if (schema.type === 'array') {
    checkLichtblickRules(schema.items, `${where}[]`);
  } else {
    assert.ok(['boolean', 'string', 'number', 'integer'].includes(schema.type), `${where}: leaf type ${schema.type}`);
  }
}

const close = (a, b, tol = 1e-9) => Math.abs(a - b) <= tol;
// R = Rz(psi) Ry(theta) Rx(phi) as a quaternion (x, y, z, w), sign fixed to w >= 0.
function quatZYX(phi, theta, psi) {
  const [cf, sf] = [Math.cos(phi / 2), Math.sin(phi / 2)];
  const [ct, st] = [Math.cos(theta / 2), Math.sin(theta / 2)];
  const [cp, sp] = [Math.cos(psi / 2), Math.sin(psi / 2)];
  return canonical({
    w: cp * ct * cf + sp * st * sf,
    x: cp * ct * sf - sp * st * cf,
    y: cp * st * cf + sp * ct * sf,
    z: sp * ct * cf - cp * st * sf,
  });
}
function canonical(q) { return q.w < 0 ? { x: -q.x, y: -q.y, z: -q.z, w: -q.w } : q; }
const aboutY = (q) => canonical({ x: 0, y: Math.sin(q / 2), z: 0, w: Math.cos(q / 2) });
function assertQuat(actual, expected, what) {
  const a = canonical(actual);
  for (const k of ['x', 'y', 'z', 'w']) assert.ok(close(a[k], expected[k], 1e-9), `${what}.${k}: ${a[k]} vs ${expected[k]}`);
}

// The server handles a connection's messages in order and does not acknowledge
// subscribeParameterUpdates: the reply to a getParameters sent after it says it was handled.
async function handled(fox, id) {
  fox.client.getParameters([], id);
  await waitFor(() => fox.parameterValues.find((p) => p.id === id), 3000, `the reply to getParameters ${id}`);
}

test('handshake: subprotocol, serverInfo with parameters and time, advertised schemas Lichtblick accepts', async () => {
  const s = await createSession(server, { scenario });
  const fox = await openFoxglove(server, `session=${s.id}`);
  assert.equal(fox.ws.protocol, 'foxglove.websocket.v1');
  const info = fox.serverInfo;
  for (const cap of ['parameters', 'parametersSubscribe', 'time']) assert.ok(info.capabilities.includes(cap), cap);
  assert.deepEqual(info.supportedEncodings, ['json']);
  assert.equal(info.sessionId, s.id);
  await waitFor(() => fox.channels.size === 6, 3000, 'six channels');
  const topics = [...fox.channels.values()].map((c) => c.topic).sort();
  assert.deepEqual(topics, ['/tf', ...TOPICS.map((t) => `/amsim/${s.id}/${t}`)].sort());
  const ajv = new Ajv2020({ strict: false });
  for (const c of fox.channels.values()) {
    assert.equal(c.encoding, 'json');
    assert.equal(c.schemaEncoding, 'jsonschema');
    assert.equal(typeof c.schema, 'string');
    const schema = JSON.parse(c.schema);
    ajv.compile(schema);  // throws on an invalid JSON Schema
    checkLichtblickRules(schema, c.topic);
  }
  assert.equal(fox.topic('/tf').schemaName, 'foxglove.FrameTransforms');
  assert.equal(fox.topic(`/amsim/${s.id}/scene`).schemaName, 'foxglove.SceneUpdate');
  assert.equal(fox.topic(`/amsim/${s.id}/events`).schemaName, 'foxglove.Log');
  assert.equal(fox.topic(`/amsim/${s.id}/reference_path`).schemaName, 'foxglove.PosesInFrame');

  // docs/foxglove-layout.json names only advertised topics and fields their schemas have.
  const layout = JSON.parse(fs.readFileSync(new URL('../../docs/foxglove-layout.json', import.meta.url), 'utf8').replaceAll('SESSION_ID', s.id));
  const plotPaths = Object.entries(layout.configById).filter(([k]) => k.startsWith('Plot!')).flatMap(([, c]) => c.paths.map((p) => p.value));
  assert.ok(plotPaths.length >= 16);
  for (const p of plotPaths) {
    const [topic, ...fields] = p.split('.');
    const channel = fox.topic(topic);
    assert.ok(channel, `layout topic ${topic}`);
    let node = JSON.parse(channel.schema);
    for (const f of fields) { node = node.properties[f]; assert.ok(node, `layout path ${p}`); }
  }
  for (const t of Object.keys(layout.configById['3D!vehicle'].topics)) assert.ok(fox.topic(t), `layout topic ${t}`);
  // The 3D panel's frame settings are read from scene.transforms (Foxglove and Lichtblick);
  // at the panel's top level they are ignored and every frame gets a large label.
  const view3d = layout.configById['3D!vehicle'];
  assert.equal(view3d.transforms, undefined, 'no top-level transforms');
  assert.deepEqual(view3d.scene.transforms, { showLabel: false, axisScale: 0.3 });
  assert.ok(fox.topic(layout.configById['RosOut!events'].topicToRender));
  await fox.close();

  // Newer clients offer foxglove.sdk.v1 (alone or first); a client that offers neither is refused.
  const sdk = await openFoxglove(server, `session=${s.id}`, { protocols: ['foxglove.sdk.v1'] });
  assert.equal(sdk.ws.protocol, 'foxglove.sdk.v1');
  await sdk.close();
  assert.equal(await upgradeStatus(server, '/foxglove'), 400);
  assert.equal(await upgradeStatus(server, '/foxglove?session=nope', { headers: { 'sec-websocket-protocol': 'foxglove.websocket.v1' } }), 404);
  assert.equal(await upgradeStatus(server, '/foxglove?bogus=1', { headers: { 'sec-websocket-protocol': 'foxglove.websocket.v1' } }), 400);
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('state, control, tf, scene and events decode; transforms follow the model; Time is sim time', async () => {
  const s = await createSession(server, { scenario });
  const fox = await openFoxglove(server, `session=${s.id}&hz=50`);
  await waitFor(() => fox.channels.size === 6, 3000, 'channels');
  for (const t of TOPICS) fox.subscribe(`/amsim/${s.id}/${t}`);
  fox.subscribe('/tf');
  const state = `/amsim/${s.id}/state`;
  await waitFor(() => fox.on(state).length >= 30 && fox.on('/tf').length >= 30, 5000, '30 state and tf messages');
  await api(server, 'POST', `/api/sessions/${s.id}/pause`);
  await waitFor(() => fox.on(`/amsim/${s.id}/events`).some((m) => /paused/.test(m.json.message)), 3000, 'a paused event');

  const states = fox.on(state);
  const first = states[0].json;
  for (const k of ['xi', 'xi_dot', 'xi_ref', 'e']) {
    assert.deepEqual(Object.keys(first[k]), ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2'], k);
  }
  for (let i = 1; i < states.length; i++) {
    assert.ok(close(states[i].json.t - states[i - 1].json.t, 0.02), `state ${i} at 50 Hz`);
    assert.equal(states[i].timestamp, BigInt(Math.round(states[i].json.t * 1e9)), 'stamped with sim time');
  }
  const control = fox.on(`/amsim/${s.id}/control`)[0].json;
  for (const k of ['u', 'f_hat', 'f', 's']) assert.equal(Object.keys(control[k]).length, 8, k);
  assert.deepEqual(Object.keys(control.c_hat), ['c1', 'c2', 'c3']);

  // The transforms at a sample are the model's kinematics at that sample's state: the base at
  // (x, y, z) with R = Rz Ry Rx, joint 1 at the body origin turning about y_B by q1, joint 2
  // one link length (0.015 m) down link 1, turning about y by q2 (the paper's geometry).
  const byStamp = new Map(states.map((m) => [m.timestamp, m.json]));
  let compared = 0;
  for (const tf of fox.on('/tf')) {
    const st = byStamp.get(tf.timestamp);
    if (!st) continue;
    const [base, link1, link2] = tf.json.transforms;
    assert.deepEqual([base.parent_frame_id, base.child_frame_id], ['world', `${s.id}/base_link`]);
    assert.deepEqual([link1.parent_frame_id, link1.child_frame_id], [`${s.id}/base_link`, `${s.id}/link1`]);
    assert.deepEqual([link2.parent_frame_id, link2.child_frame_id], [`${s.id}/link1`, `${s.id}/link2`]);
    const xi = st.xi;
    assert.ok(close(base.translation.x, xi.x) && close(base.translation.y, xi.y) && close(base.translation.z, xi.z));
    assertQuat(base.rotation, quatZYX(xi.phi, xi.theta, xi.psi), 'base rotation');
    for (const k of ['x', 'y', 'z']) assert.ok(close(link1.translation[k], 0, 1e-12), `joint 1 offset ${k}`);
    assertQuat(link1.rotation, aboutY(xi.q1), 'link1 rotation');
    assert.ok(close(link2.translation.x, 0, 1e-12) && close(link2.translation.y, 0, 1e-12) && close(link2.translation.z, -0.015, 1e-12));
    assertQuat(link2.rotation, aboutY(xi.q2), 'link2 rotation');
    // The reference moves with the sim time: world -> <id>/reference at the sample's xi_ref.
    const ref = tf.json.transforms[3];
    assert.deepEqual([ref.parent_frame_id, ref.child_frame_id], ['world', `${s.id}/reference`]);
    const r = st.xi_ref;
    assert.ok(close(ref.translation.x, r.x) && close(ref.translation.y, r.y) && close(ref.translation.z, r.z), 'reference position');
    assertQuat(ref.rotation, quatZYX(r.phi, r.theta, r.psi), 'reference attitude');
    const sec = Number(tf.timestamp / 1000000000n), nsec = Number(tf.timestamp % 1000000000n);
    assert.deepEqual(base.timestamp, { sec, nsec });
    compared++;
  }
  assert.ok(compared >= 20, `compared ${compared} transforms`);

  // The scene arrives once on subscribe: body, links and marker, one entity per frame.
  const scenes = fox.on(`/amsim/${s.id}/scene`);
  assert.equal(scenes.length, 1);
  const entities = scenes[0].json.entities;
  assert.deepEqual(entities.map((e) => e.frame_id), [`${s.id}/base_link`, `${s.id}/link1`, `${s.id}/link2`, `${s.id}/reference`]);
  assert.deepEqual(entities[3].spheres[0].pose.position, { x: 0, y: 0, z: 0 }, 'the marker sits on the moving reference frame');
  const refs = fox.on('/tf').map((m) => m.json.transforms[3].translation);
  assert.ok(Math.hypot(refs.at(-1).x - refs[0].x, refs.at(-1).y - refs[0].y) > 0.01, 'the reference frame moved');
  assert.equal(entities[0].cubes.length, 1);
  assert.equal(entities[0].cylinders.length, 4, 'four rotor discs');
  assert.equal(entities[1].cylinders[0].size.z, 0.015, 'link 1 sized from the scenario');
  assert.ok(entities.every((e) => e.frame_locked));
  const path = fox.on(`/amsim/${s.id}/reference_path`);
  assert.equal(path.length, 1);
  assert.ok(path[0].json.poses.length > 100);
  assert.equal(path[0].json.frame_id, 'world');

  // Time: the sim clock, never backwards, reaching the stamps of the messages.
  assert.ok(fox.times.length >= 30);
  for (let i = 1; i < fox.times.length; i++) assert.ok(fox.times[i] > fox.times[i - 1], 'Time increases');
  assert.ok(fox.times.at(-1) >= states.at(-1).timestamp);
  await fox.close();
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('the reference path is sampled finely for any run length', async () => {
  // The paper's reference: a circle of radius 1 at z = 6 with a 4 s period. A pose every
  // period / 48 keeps the chord under 2 sin(pi / 48) = 0.131 m, for a 600 s run as for a 10 h
  // one (which is capped at 12,000 poses: the first 1000 s of the circle, which repeats).
  for (const [duration, atLeast] of [[600, (600 / 4) * 48], [36000, 12000]]) {
    const s = await createSession(server, { scenario: { preset: 'paper', duration } });
    await api(server, 'POST', `/api/sessions/${s.id}/pause`);
    const fox = await openFoxglove(server, `session=${s.id}`);
    await waitFor(() => fox.channels.size === 6, 3000, 'channels');
    fox.subscribe(`/amsim/${s.id}/reference_path`);
    const [path] = await waitFor(() => fox.on(`/amsim/${s.id}/reference_path`).length && fox.on(`/amsim/${s.id}/reference_path`), 5000, 'the path');
    const poses = path.json.poses.map((p) => p.position);
    assert.ok(poses.length >= atLeast && poses.length <= 12002, `${duration} s: ${poses.length} poses`);
    assert.ok(close(poses[0].x, 0) && close(poses[0].y, 1) && close(poses[0].z, 6), 'starts at the reference at t = 0');
    let longest = 0;
    for (let i = 1; i < poses.length; i++) longest = Math.max(longest, Math.hypot(poses[i].x - poses[i - 1].x, poses[i].y - poses[i - 1].y));
    assert.ok(longest <= 2 * Math.sin(Math.PI / 48) + 1e-9, `${duration} s: poses at most a 48th of the circle apart, got ${longest}`);
    for (const p of poses) assert.ok(close(Math.hypot(p.x, p.y), 1, 1e-9) && close(p.z, 6), 'on the circle');
    await fox.close();
    await api(server, 'DELETE', `/api/sessions/${s.id}`);
  }
});

// The messages of the last replay of `topic`: from the last one stamped at the run's start.
function lastReplay(fox, topic, t0) {
  const all = fox.on(topic);
  const start = all.map((m) => m.timestamp).lastIndexOf(t0);
  return start < 0 ? [] : all.slice(start);
}

test('an ended run, in memory and after a restart, replays its recording on sim time and points to the MCAP export', async () => {
  const dataDir = tempDataDir();
  let own = await startServer(['--data-dir', dataDir]);
  try {
    const s = await createSession(own, { scenario: { preset: 'paper', duration: 0.5 }, mode: 'fast' });
    await waitFor(async () => (await api(own, 'GET', `/api/sessions/${s.id}`)).body.settled === true, 20000, 'the run to end and settle');
    const recorded = (await api(own, 'GET', `/api/sessions/${s.id}/samples`)).body.samples;
    assert.ok(recorded.length >= 50, `${recorded.length} recorded samples`);
    const ns = (t) => BigInt(Math.round(t * 1e9));
    const t0 = ns(recorded[0].t);
    for (const phase of ['in memory', 'archived']) {
      const fox = await openFoxglove(own, `session=${s.id}`);
      assert.ok(fox.serverInfo.capabilities.includes('time'), phase);
      await waitFor(() => fox.channels.size === 6, 3000, `${phase}: six channels`);
      const status = await waitFor(() => fox.statuses.find((st) => /has ended/.test(st.message)), 3000, `${phase}: the recording status`);
      assert.equal(status.level, 0);
      assert.match(status.message, /\(finished at t = 0\.5 s\)/);
      assert.match(status.message, new RegExp(`${recorded.length} samples replayed on sim time`));
      assert.ok(status.message.includes(`GET /api/sessions/${s.id}/export?format=mcap`) && status.message.includes(`amsim runs export ${s.id} --format mcap`), status.message);
      for (const t of TOPICS) fox.subscribe(`/amsim/${s.id}/${t}`);
      fox.subscribe('/tf');
      const state = `/amsim/${s.id}/state`;
      await waitFor(() => lastReplay(fox, state, t0).length === recorded.length && lastReplay(fox, '/tf', t0).length === recorded.length &&
                          fox.on(`/amsim/${s.id}/events`).some((m) => /is finished/.test(m.json.message)), 10000, `${phase}: the recorded samples`);
      const states = lastReplay(fox, state, t0);
      assert.deepEqual(states.map((m) => m.json.step), recorded.map((r) => r.step), `${phase}: every recorded sample, in order`);
      for (const [i, m] of states.entries()) {
        assert.equal(m.timestamp, ns(recorded[i].t), 'stamped with its sim time');
        assert.equal(m.clock, m.timestamp, 'Time reached its stamp before it (Foxglove stamps it with that)');
        assert.deepEqual(m.json.xi, Object.fromEntries(['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2'].map((k, j) => [k, recorded[i].xi[j]])), 'the recorded state');
      }
      const lastTf = lastReplay(fox, '/tf', t0).at(-1).json.transforms;
      const end = states.at(-1).json;
      assert.ok(close(lastTf[0].translation.x, end.xi.x) && close(lastTf[0].translation.z, end.xi.z), `${phase}: the vehicle where the run ended`);
      assert.deepEqual(lastTf[3].child_frame_id, `${s.id}/reference`);
      assert.ok(fox.on(`/amsim/${s.id}/scene`).length >= 1 && fox.on(`/amsim/${s.id}/reference_path`).length >= 1, `${phase}: scene and path`);
      assert.equal(fox.times.at(-1), ns(recorded.at(-1).t), `${phase}: the clock ends at the run's end`);
      await fox.close();
      if (phase === 'in memory') {
        assert.equal(await own.stop(), 0);
        own = await startServer(['--data-dir', dataDir]);
      }
    }
    // An unknown run is still refused at the upgrade.
    assert.equal(await upgradeStatus(own, '/foxglove?session=nope', { headers: { 'sec-websocket-protocol': 'foxglove.websocket.v1' } }), 404);
  } finally {
    await own.stop();
    fs.rmSync(dataDir, { recursive: true, force: true });
  }
});

test('gains are parameters: get, set through the command log, bad values named, HTTP changes pushed', async () => {
  const s = await createSession(server, { scenario });
  const fox = await openFoxglove(server, `session=${s.id}&hz=50`);
  const prefix = `/amsim/${s.id}/gains/`;
  fox.client.getParameters([], 'all');
  const all = await waitFor(() => fox.parameterValues.find((p) => p.id === 'all'), 3000, 'parameterValues');
  const byName = new Map(all.parameters.map((p) => [p.name, p]));
  assert.equal(byName.get(`${prefix}k`).type, 'float64_array');
  assert.equal(byName.get(`${prefix}k`).value.length, 8);
  assert.equal(byName.get(`${prefix}L1`).type, 'float64');

  // An integer is a valid float64 (JavaScript cannot tell 0 from 0.0).
  fox.subscribe(`/amsim/${s.id}/control`);
  fox.client.setParameters([{ name: `${prefix}L1`, value: 0 }], 'set1');
  const set = await waitFor(() => fox.parameterValues.find((p) => p.id === 'set1'), 3000, 'setParameters reply');
  assert.deepEqual(set.parameters, [{ name: `${prefix}L1`, value: 0, type: 'float64' }]);
  const log = await waitFor(async () => {
    const r = await api(server, 'GET', `/api/sessions/${s.id}/commands`);
    const c = r.body.commands.find((x) => x.kind === 'gains');
    return c && c.status === 'applied' ? c : null;
  }, 3000, 'the gains command to be applied');
  assert.deepEqual(log.patch, { L1: 0 });
  const info = fox.statuses.find((st) => st.level === 0 && /setParameters/.test(st.message));
  const [, seq, at] = info.message.match(/command (\d+) takes effect at t = (\S+) s/);
  assert.equal(Number(seq), log.seq);
  assert.match(at, /^\d+(\.\d{1,9})?$/, 'sim time to the nanosecond, not a double\'s tail');
  assert.ok(Math.abs(Number(at) - log.t) <= 5e-10, `the reported time ${at} is the command log's ${log.t}`);
  // In the telemetry: with L1 = 0, c1 stops adapting after the applied time.
  await waitFor(() => fox.on(`/amsim/${s.id}/control`).filter((m) => m.json.t > log.t).length >= 5, 3000, 'control after the change');
  const after = fox.on(`/amsim/${s.id}/control`).filter((m) => m.json.t > log.t);
  assert.ok(after.every((m) => m.json.c_hat.c1 === after[0].json.c_hat.c1), 'c1 frozen once L1 = 0');

  // A value the law rejects comes back as an error status naming the parameter.
  fox.client.setParameters([{ name: `${prefix}k`, value: [1, 1, 1, 1, 1, 1, 1, -2] }]);
  const bad = await waitFor(() => fox.statuses.find((st) => st.level === 2), 3000, 'an error status');
  assert.match(bad.message, new RegExp(`${prefix}k`));
  assert.match(bad.message, /q2/);
  assert.match(bad.message, new RegExp(`^setParameters ${prefix}k: gain 'k'`), 'the parameter named once, then the reason');
  assert.doesNotMatch(bad.message, /gains\.k:/, 'the path is not repeated');
  fox.client.setParameters([{ name: '/amsim/nope/gains/k', value: 1 }]);
  await waitFor(() => fox.statuses.filter((st) => st.level === 2).length >= 2, 3000, 'an unknown parameter refused');

  // A change over HTTP reaches a client watching that parameter.
  fox.client.subscribeParameterUpdates([`${prefix}L2`]);
  await handled(fox, 'watch-L2');
  const patched = await api(server, 'PATCH', `/api/sessions/${s.id}/gains`, { L2: 0.5 });
  assert.equal(patched.status, 200);
  const pushed = await waitFor(() => fox.parameterValues.find((p) => p.id === undefined), 3000, 'a pushed update');
  assert.deepEqual(pushed.parameters, [{ name: `${prefix}L2`, value: 0.5, type: 'float64' }]);
  await fox.close();
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('a slow client loses its own telemetry with a warning, the other keeps its rate; a stalled one is cut off', async () => {
  const s = await createSession(server, { scenario });
  const healthy = await openFoxglove(server, `session=${s.id}&hz=100`);
  const slow = await openFoxglove(server, `session=${s.id}&hz=5000`);
  await waitFor(() => healthy.channels.size === 6 && slow.channels.size === 6, 3000, 'channels');
  for (const fox of [healthy, slow]) {
    fox.subscribe(`/amsim/${s.id}/state`);
    fox.subscribe(`/amsim/${s.id}/events`);
  }
  await new Promise((r) => setTimeout(r, 200));
  const droppedBefore = (await api(server, 'GET', '/api/stats')).body.frames_dropped;
  slow.ws._socket.pause();
  // Paused until the server has had to drop some of its frames: how long the kernel's
  // socket buffers take to fill depends on the machine, so wait for the drops themselves.
  await waitFor(async () => (await api(server, 'GET', '/api/stats')).body.frames_dropped > droppedBefore + 100,
    10000, 'the server to drop frames of the paused client');
  await api(server, 'POST', `/api/sessions/${s.id}/pause`);
  slow.ws._socket.resume();
  const warning = await waitFor(() => slow.statuses.find((st) => st.level === 1), 5000, 'a send-buffer warning');
  assert.match(warning.message, /dropped/);
  // Events are never dropped: the slow client still gets the pause.
  await waitFor(() => slow.on(`/amsim/${s.id}/events`).some((m) => /paused/.test(m.json.message)), 5000, 'the paused event');
  assert.deepEqual(healthy.statuses.filter((st) => st.level === 1), [], 'the healthy client lost nothing');
  const frames = healthy.on(`/amsim/${s.id}/state`);
  assert.ok(frames.length > 100, `healthy client got ${frames.length} messages`);
  for (let i = 1; i < frames.length; i++) assert.ok(close(frames[i].json.t - frames[i - 1].json.t, 0.01), `gap at ${frames[i].json.t}`);
  await healthy.close();
  await slow.close();

  // One that stays stalled past --stall-timeout (3 s) is cut off.
  const stalled = await openFoxglove(server, `session=${s.id}&hz=5000`);
  await api(server, 'POST', `/api/sessions/${s.id}/resume`);
  stalled.subscribe(`/amsim/${s.id}/state`);
  await new Promise((r) => setTimeout(r, 200));
  stalled.ws._socket.pause();
  await waitFor(async () => (await api(server, 'GET', '/api/stats')).body.clients === 0, 8000, 'the server to drop the stalled client');
  stalled.ws._socket.resume();
  await waitFor(() => stalled.closed, 5000, 'the stalled client to see the close');
  await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('without ?session every live session is offered; deleting one unadvertises its channels', async () => {
  const fox = await openFoxglove(server);
  assert.ok(!fox.serverInfo.capabilities.includes('time'), 'no sim clock without a bound session');
  const s = await createSession(server, { scenario });
  await waitFor(() => fox.topic(`/amsim/${s.id}/state`), 3000, 'the new session advertised');
  const ids = [...fox.channels.values()].filter((c) => c.topic.startsWith(`/amsim/${s.id}/`)).map((c) => c.id);
  assert.equal(ids.length, 5);
  fox.subscribe('/tf');
  await waitFor(() => fox.on('/tf').some((m) => m.json.transforms[0].child_frame_id === `${s.id}/base_link`), 3000, 'its frames on /tf');
  assert.equal((await api(server, 'DELETE', `/api/sessions/${s.id}`)).status, 200);
  await waitFor(() => ids.every((id) => fox.unadvertised.includes(id)), 3000, 'unadvertise of its channels');
  assert.ok(fox.topic('/tf'), '/tf stays');
  await fox.close();
});

test('a late /events subscriber is told the state first; watched gains of a session advertised later are pushed', async () => {
  const fox = await openFoxglove(server);
  const a = await createSession(server, { scenario });
  await waitFor(() => fox.topic(`/amsim/${a.id}/events`), 3000, 'the session advertised');
  await new Promise((r) => setTimeout(r, 200));  // it has been running a while
  fox.subscribe(`/amsim/${a.id}/events`);
  const first = await waitFor(() => fox.on(`/amsim/${a.id}/events`)[0], 3000, 'a first event');
  assert.match(first.json.message, /running/, 'the current state, although it was announced before the subscription');

  // The client names the gains of the next session (ids are <prefix>-<counter>) before that
  // session exists; when it is advertised, changes to those gains reach the client.
  const [, prefix, n] = a.id.match(/^(.*)-(\d+)$/);
  const next = `${prefix}-${Number(n) + 1}`;
  fox.client.subscribeParameterUpdates([`/amsim/${next}/gains/L2`]);
  await handled(fox, 'watch-next');
  const b = await createSession(server, { scenario });
  assert.equal(b.id, next, 'session ids count up');
  await waitFor(() => fox.topic(`/amsim/${b.id}/state`), 3000, 'the second session advertised');
  assert.equal((await api(server, 'PATCH', `/api/sessions/${b.id}/gains`, { L2: 0.25 })).status, 200);
  const pushed = await waitFor(() => fox.parameterValues.find((p) => p.id === undefined), 3000, 'a pushed update');
  assert.deepEqual(pushed.parameters, [{ name: `/amsim/${b.id}/gains/L2`, value: 0.25, type: 'float64' }]);
  await fox.close();
  for (const s of [a, b]) await api(server, 'DELETE', `/api/sessions/${s.id}`);
});

test('the token is required when set, on /foxglove and on --foxglove-listen', async () => {
  const guarded = await startServer(['--token', 'fox-token', '--foxglove-listen', '127.0.0.1:0']);
  try {
    const headers = { 'sec-websocket-protocol': 'foxglove.websocket.v1' };
    assert.equal(await upgradeStatus(guarded, '/foxglove', { headers }), 401);
    assert.equal(await upgradeStatus(guarded, '/foxglove?token=wrong', { headers }), 401);
    assert.equal(await upgradeStatus(guarded, '/foxglove?token=fox-token', { headers, origin: 'http://evil.example' }), 403);
    const fox = await openFoxglove(guarded, 'token=fox-token');
    assert.ok(fox.topic('/tf'));
    await fox.close();

    // The Foxglove-only port: any path is the endpoint (Foxglove's ws://host:8765), same rules.
    const port = Number((await waitFor(() => guarded.stdout.match(/foxglove on 127\.0\.0\.1:(\d+)/), 3000, 'the foxglove port'))[1]);
    const own = { port };
    assert.equal(await upgradeStatus(own, '/', { headers }), 401);
    const s = await createSession(guarded, { scenario: { ...scenario, duration: 2 } }).catch(() => null);
    assert.equal(s, null, 'the API needs the token too');
    const direct = await openFoxglove(own, 'token=fox-token', { path: '/' });
    assert.ok(direct.topic('/tf'));
    await direct.close();
    assert.equal((await fetch(`http://127.0.0.1:${port}/api/health?token=fox-token`)).status, 404, 'no HTTP API on that port');
  } finally {
    await guarded.stop();
  }
});

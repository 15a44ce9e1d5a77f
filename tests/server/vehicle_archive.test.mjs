// URDF vehicles (models/arm3_pyp.urdf: 9 coordinates, models/dual_arm.urdf: 10) through
// the real server, given as model.urdf_text: the archive holds the live samples bit for
// bit (every streamed frame equals its archived sample; a fast run's archive equals
// `amsim run --csv`), CSV and MCAP exports have a column / field per joint and a /tf
// frame per link, a replay is bit-identical, and a Foxglove client sees the vehicle's tf
// frames and scene entities, live and from the recording.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { McapIndexedReader } from '@mcap/core';
import { loadDecompressHandlers } from '@mcap/support';
import { AMSIM, startServer, api, createSession, openSocket, tempDataDir, waitFor, waitForState } from './harness.mjs';
import { openFoxglove } from './foxglove_client.mjs';

const MODELS = new URL('../../models/', import.meta.url).pathname;
const urdf = (file) => fs.readFileSync(path.join(MODELS, file), 'utf8');
const BASE = ['x', 'y', 'z', 'phi', 'theta', 'psi'];
const VEHICLES = {
  arm3: {
    file: 'arm3_pyp.urdf',
    joints: ['shoulder_pitch', 'wrist_yaw', 'wrist_pitch'],
    bodies: ['upper_arm', 'wrist', 'forearm'],
    // The root link's own name, and the link a fixed joint merged into forearm.
    fixed: ['base', 'gripper'],
    // Per body frame entity: [cubes, cylinders, spheres] from the URDF's visuals.
    shapes: { body: [1, 0, 0], upper_arm: [0, 1, 0], wrist: [0, 1, 0], forearm: [1, 1, 0] },
  },
  dual: {
    file: 'dual_arm.urdf',
    joints: ['left_shoulder', 'left_elbow', 'right_shoulder', 'right_elbow'],
    bodies: ['left_upper', 'left_lower', 'right_upper', 'right_lower'],
    fixed: ['base'],
    shapes: { body: [1, 0, 0], left_upper: [0, 1, 0], left_lower: [0, 1, 0], right_upper: [0, 1, 0], right_lower: [0, 1, 0] },
  },
};
const FIELDS = ['xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's'];

let server;
let dataDir;
before(async () => {
  dataDir = tempDataDir();
  server = await startServer(['--data-dir', dataDir]);
});
after(async () => {
  await server.stop();
  fs.rmSync(dataDir, { recursive: true, force: true });
});

// The paper's scenario (dt = 1e-4 s) on the URDF's vehicle.
const scenarioOf = (v, overrides = {}) => ({ preset: 'paper', model: { urdf_text: urdf(v.file) }, duration: 0.4, ...overrides });

async function archivedWhole(id) {
  await waitFor(async () => (await api(server, 'GET', `/api/sessions/${id}`)).body.archive?.state === 'complete', 15000,
    `run ${id} archived whole`);
}

async function archivedSamples(id) {
  const r = await api(server, 'GET', `/api/sessions/${id}/samples?source=archive`);
  assert.equal(r.status, 200, JSON.stringify(r.body));
  assert.equal(r.body.source, 'archive');
  return r.body.samples;
}

function readable(bytes) {
  return {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
}

test('the server runs a URDF vehicle, with a built-in or an external law, and refuses a file path', async () => {
  const byPath = await api(server, 'POST', '/api/sessions', { scenario: { model: { urdf: path.join(MODELS, 'arm3_pyp.urdf') } } });
  assert.equal(byPath.status, 400);
  assert.match(byPath.body.error.path, /model\.urdf/);
  const external = await api(server, 'POST', '/api/sessions', {
    scenario: { ...scenarioOf(VEHICLES.arm3), controller: { type: 'external' } },
  });
  assert.equal(external.status, 201, JSON.stringify(external.body));
  assert.equal(external.body.coordinates.length, 9);
  assert.equal((await api(server, 'POST', `/api/sessions/${external.body.id}/stop`)).status, 200);
});

for (const [key, v] of Object.entries(VEHICLES)) {
  const names = [...BASE, ...v.joints];

  test(`${key}: every streamed sample of a live run is archived bit for bit; CSV has its joints`, async () => {
    const s = await createSession(server, { scenario: scenarioOf(v), history_hz: 1000, archive_hz: 1000 });
    const sock = await openSocket(server, `/api/sessions/${s.id}/stream?hz=1000`);
    await waitForState(server, s.id, 'finished', 15000);
    await archivedWhole(s.id);
    const streamed = sock.messages.filter((m) => m.type === 'sample');
    await sock.close();
    assert.ok(streamed.length >= 100, `${streamed.length} frames streamed`);
    const archived = await archivedSamples(s.id);
    assert.equal(archived.length, 401, 'the 0.4 s run at 1 kHz');
    const byStep = new Map(archived.map((a) => [a.step, a]));
    for (const f of streamed) {
      const a = byStep.get(f.step);
      assert.ok(a, `step ${f.step} archived`);
      assert.equal(a.t, f.t);
      for (const field of FIELDS) {
        assert.equal(a[field].length, names.length, `${field} has ${names.length} entries`);
        assert.deepEqual(a[field], f[field], `${field} at step ${f.step}`);
      }
      assert.deepEqual(a.c_hat, f.c_hat);
    }

    // CSV: a column per coordinate name, the same numbers (round-trip text).
    const csv = await fetch(`${server.base}/api/sessions/${s.id}/samples?format=csv&source=archive`).then((r) => r.text());
    const [header, ...rows] = csv.trim().split('\n');
    const columns = header.split(',');
    assert.equal(columns.length, 2 + 8 * names.length + 3);
    for (const n of v.joints) {
      assert.ok(columns.includes(`${n} [rad]`), `${n} column in ${header}`);
      assert.ok(columns.includes(`u_${n} [N m]`) || columns.some((c) => c.startsWith(`u_${n} `)), `u_${n} column`);
    }
    assert.equal(rows.length, archived.length);
    const last = rows.at(-1).split(',').map(Number);
    assert.equal(last[1], archived.at(-1).step);
    assert.deepEqual(last.slice(2, 2 + names.length), archived.at(-1).xi);
  });

  test(`${key}: a fast run's archive equals amsim run --out, and its replay is bit-identical`, async () => {
    const scenario = scenarioOf(v, { duration: 0.3 });
    const s = await createSession(server, { scenario, mode: 'fast', archive_hz: 1000 });
    const done = await waitForState(server, s.id, 'finished', 15000);
    await archivedWhole(s.id);
    const samples = await archivedSamples(s.id);
    assert.equal(samples.length, 301);

    // The same engine in another process: the archive holds what was simulated.
    const dir = fs.mkdtempSync(path.join(dataDir, 'cli-'));
    fs.writeFileSync(path.join(dir, 'scenario.json'), JSON.stringify(scenario));
    const cli = spawnSync(AMSIM, ['run', '--scenario', path.join(dir, 'scenario.json'), '--out', path.join(dir, 'run.csv'), '--out-hz', '1000'], { encoding: 'utf8' });
    assert.equal(cli.status, 0, cli.stderr);
    const exported = await fetch(`${server.base}/api/sessions/${s.id}/samples?format=csv&source=archive`).then((r) => r.text());
    assert.equal(exported, fs.readFileSync(path.join(dir, 'run.csv'), 'utf8'), 'archived CSV = amsim run --out');

    // The CLI reads the same archive.
    const out = path.join(dir, 'export.csv');
    const runs = spawnSync(AMSIM, ['runs', 'export', s.id, '-o', out, '--data-dir', dataDir], { encoding: 'utf8' });
    assert.equal(runs.status, 0, runs.stderr);
    assert.equal(fs.readFileSync(out, 'utf8'), exported);

    const r = await api(server, 'POST', `/api/sessions/${s.id}/replay`, { mode: 'fast' });
    assert.equal(r.status, 201, JSON.stringify(r.body));
    const replay = await waitForState(server, r.body.id, 'finished', 15000);
    await archivedWhole(r.body.id);
    assert.equal(replay.replay_of, s.id);
    assert.deepEqual(replay.metrics, done.metrics, 'metrics to the bit');
    assert.deepEqual(await archivedSamples(r.body.id), samples, 'every sample to the bit');
  });

  test(`${key}: the MCAP export has its joints' fields and a /tf frame per link`, async () => {
    const s = await createSession(server, { scenario: scenarioOf(v, { duration: 0.2 }), mode: 'fast', archive_hz: 1000 });
    await waitForState(server, s.id, 'finished', 15000);
    await archivedWhole(s.id);
    const samples = await archivedSamples(s.id);
    const bytes = new Uint8Array(await fetch(`${server.base}/api/sessions/${s.id}/export?format=mcap`).then((r) => r.arrayBuffer()));
    const reader = await McapIndexedReader.Initialize({ readable: readable(bytes), decompressHandlers: await loadDecompressHandlers() });
    const topics = [...reader.channelsById.values()].map((c) => c.topic).sort();
    assert.deepEqual(topics, ['/tf', ...['state', 'control', 'events', 'scene', 'reference_path'].map((t) => `/amsim/${s.id}/${t}`)].sort());
    const schemaOf = (topic) => {
      const c = [...reader.channelsById.values()].find((ch) => ch.topic === topic);
      return JSON.parse(new TextDecoder().decode(reader.schemasById.get(c.schemaId).data));
    };
    assert.deepEqual(Object.keys(schemaOf(`/amsim/${s.id}/state`).properties.xi.properties), names);
    assert.deepEqual(Object.keys(schemaOf(`/amsim/${s.id}/control`).properties.u.properties), names);

    const byTopic = new Map();
    for await (const m of reader.readMessages()) {
      const topic = reader.channelsById.get(m.channelId).topic;
      if (!byTopic.has(topic)) byTopic.set(topic, []);
      byTopic.get(topic).push(JSON.parse(new TextDecoder().decode(m.data)));
    }
    const states = byTopic.get(`/amsim/${s.id}/state`);
    assert.equal(states.length, samples.length);
    for (let i = 0; i < samples.length; i += 37) {
      assert.deepEqual(Object.keys(states[i].xi), names);
      assert.deepEqual(names.map((n) => states[i].xi[n]), samples[i].xi, `state ${i} = archived sample`);
    }
    const tfs = byTopic.get('/tf');
    assert.equal(tfs.length, samples.length);
    const children = tfs[0].transforms.map((t) => t.child_frame_id).sort();
    const frames = ['base_link', ...v.bodies, ...v.fixed, 'reference'].map((f) => `${s.id}/${f}`).sort();
    assert.deepEqual(children, frames);
    const scene = byTopic.get(`/amsim/${s.id}/scene`)[0];
    checkScene(scene, s.id, v);
  });

  test(`${key}: a Foxglove client sees the vehicle's tf frames and scene, live and recorded`, async () => {
    const s = await createSession(server, { scenario: scenarioOf(v, { duration: 1.5 }) });
    const live = await openFoxglove(server, `session=${s.id}`);
    await waitFor(() => live.topic('/tf') && live.topic(`/amsim/${s.id}/scene`), 3000, 'the session advertised');
    live.subscribe('/tf');
    live.subscribe(`/amsim/${s.id}/scene`);
    live.subscribe(`/amsim/${s.id}/state`);
    await waitFor(() => live.on('/tf').length >= 5 && live.on(`/amsim/${s.id}/scene`).length >= 1 && live.on(`/amsim/${s.id}/state`).length >= 5,
      5000, 'tf, scene and state messages');
    const frames = ['base_link', ...v.bodies, ...v.fixed, 'reference'].map((f) => `${s.id}/${f}`).sort();
    assert.deepEqual(live.on('/tf').at(-1).json.transforms.map((t) => t.child_frame_id).sort(), frames);
    // Every frame's parent is world or another of its frames.
    for (const t of live.on('/tf').at(-1).json.transforms)
      assert.ok(t.parent_frame_id === 'world' || frames.includes(t.parent_frame_id), `${t.parent_frame_id} -> ${t.child_frame_id}`);
    assert.deepEqual(Object.keys(live.on(`/amsim/${s.id}/state`).at(-1).json.e), names);
    const schema = JSON.parse(live.topic(`/amsim/${s.id}/state`).schema);
    assert.deepEqual(Object.keys(schema.properties.e.properties), names);
    checkScene(live.on(`/amsim/${s.id}/scene`)[0].json, s.id, v);
    await live.close();
    await waitForState(server, s.id, 'finished', 10000);

    const recorded = await openFoxglove(server, `session=${s.id}`);
    await waitFor(() => recorded.topic('/tf') && recorded.topic(`/amsim/${s.id}/scene`), 3000, 'the recording advertised');
    recorded.subscribe('/tf');
    recorded.subscribe(`/amsim/${s.id}/scene`);
    await waitFor(() => recorded.on('/tf').length >= 10 && recorded.on(`/amsim/${s.id}/scene`).length >= 1, 5000, 'the recording replayed');
    assert.deepEqual(recorded.on('/tf').at(-1).json.transforms.map((t) => t.child_frame_id).sort(), frames);
    checkScene(recorded.on(`/amsim/${s.id}/scene`)[0].json, s.id, v);
    assert.ok(recorded.statuses.some((st) => /this is its recording/.test(st.message)));
    await recorded.close();
  });
}

// One frame-locked entity per body frame with shapes, each primitive the URDF's, and the
// reference marker.
function checkScene(scene, id, v) {
  const byId = new Map(scene.entities.map((e) => [e.id, e]));
  for (const [name, [cubes, cylinders, spheres]] of Object.entries(v.shapes)) {
    const e = byId.get(`${id}/${name}`);
    assert.ok(e, `entity ${id}/${name} in ${[...byId.keys()]}`);
    assert.equal(e.frame_id, `${id}/${name === 'body' ? 'base_link' : name}`);
    assert.equal(e.frame_locked, true);
    assert.equal(e.cubes.length, cubes, `${name} cubes`);
    assert.equal(e.cylinders.length, cylinders, `${name} cylinders`);
    assert.equal(e.spheres.length, spheres, `${name} spheres`);
    for (const c of e.cylinders) assert.equal(c.size.x, c.size.y, 'a cylinder is round');
  }
  assert.ok(byId.has(`${id}/reference`));
  assert.equal(scene.entities.length, Object.keys(v.shapes).length + 1);
}

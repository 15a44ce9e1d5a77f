// MCAP export (GET /api/sessions/{id}/export?format=mcap and `amsim runs export --format
// mcap`) read back with @mcap/core's indexed reader: channels, schemas, message counts and
// last timestamp match the archive; CRCs (chunks, summary, and the data section, checked
// here) and the format are verified by reading every message.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';
import { McapIndexedReader } from '@mcap/core';
import { loadDecompressHandlers } from '@mcap/support';
import { AMSIM, startServer, api, createSession, tempDataDir, waitFor, waitForState } from './harness.mjs';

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

function readable(bytes) {
  return {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
}

async function checkMcap(bytes, id, samples, commands) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const reader = await McapIndexedReader.Initialize({ readable: readable(bytes), decompressHandlers: await loadDecompressHandlers() });
  const topics = [...reader.channelsById.values()].map((c) => c.topic).sort();
  const expected = ['state', 'control', 'events', 'scene', 'reference_path'].map((t) => `/amsim/${id}/${t}`);
  assert.deepEqual(topics, [...expected, '/tf'].sort());
  for (const c of reader.channelsById.values()) {
    assert.equal(c.messageEncoding, 'json');
    const schema = reader.schemasById.get(c.schemaId);
    assert.equal(schema.encoding, 'jsonschema');
    assert.equal(JSON.parse(new TextDecoder().decode(schema.data)).type, 'object');
  }
  assert.ok(reader.chunkIndexes.length >= 2, `${reader.chunkIndexes.length} chunks`);
  assert.ok(reader.chunkIndexes.every((c) => c.compression === 'zstd'));

  // The data section's CRC (the TypeScript readers do not check it).
  const footerStart = bytes.length - 8 - (1 + 8 + 20);
  const summaryStart = Number(view.getBigUint64(footerStart + 9, true));
  const dataEnd = summaryStart - 13;
  assert.equal(bytes[dataEnd], 0x0f, 'a Data End record before the summary');
  assert.equal(view.getUint32(dataEnd + 9, true), zlib.crc32(bytes.subarray(0, dataEnd)), 'data section CRC');

  const byTopic = new Map();
  let last = 0n;
  for await (const m of reader.readMessages()) {  // validates chunk CRCs
    const topic = reader.channelsById.get(m.channelId).topic;
    if (!byTopic.has(topic)) byTopic.set(topic, []);
    byTopic.get(topic).push(m);
    assert.ok(m.logTime >= last, 'messages in log-time order');
    last = m.logTime;
  }
  const states = byTopic.get(`/amsim/${id}/state`);
  assert.equal(states.length, samples.length, 'one state message per archived sample');
  assert.equal(byTopic.get(`/amsim/${id}/control`).length, samples.length);
  assert.equal(byTopic.get('/tf').length, samples.length);
  const lastState = JSON.parse(new TextDecoder().decode(states.at(-1).data));
  assert.equal(lastState.t, samples.at(-1).t);
  assert.equal(states.at(-1).logTime, BigInt(Math.round(samples.at(-1).t * 1e9)), 'stamped with sim time');
  assert.equal(reader.statistics.messageEndTime, states.at(-1).logTime);
  assert.equal(reader.statistics.messageCount, BigInt([...byTopic.values()].reduce((n, v) => n + v.length, 0)));
  assert.equal(byTopic.get(`/amsim/${id}/scene`).length, 1);
  const events = byTopic.get(`/amsim/${id}/events`).map((m) => JSON.parse(new TextDecoder().decode(m.data)).message);
  assert.ok(events.some((e) => /finished/.test(e)), 'the end of the run is an event');
  assert.equal(events.filter((e) => /^command gains applied/.test(e)).length, commands.filter((c) => c.kind === 'gains').length);
}

test('an exported 10 s run opens in the indexed reader and matches the archive', async () => {
  const s = await createSession(server, { scenario: { preset: 'paper', duration: 10 }, mode: 'fast', archive_hz: 100 });
  await api(server, 'PATCH', `/api/sessions/${s.id}/gains`, { L1: 0.5 });
  await waitForState(server, s.id, 'finished', 30000);
  await waitFor(async () => (await api(server, 'GET', `/api/sessions/${s.id}`)).body.archive.state === 'complete', 10000, 'the archive to hold the whole run');
  const samples = (await api(server, 'GET', `/api/sessions/${s.id}/export`)).body.samples.samples;
  const commands = (await api(server, 'GET', `/api/sessions/${s.id}/commands`)).body.commands;
  assert.ok(samples.length >= 1000, `${samples.length} archived samples`);

  const res = await fetch(`${server.base}/api/sessions/${s.id}/export?format=mcap`);
  assert.equal(res.status, 200);
  assert.equal(res.headers.get('content-type'), 'application/octet-stream');
  assert.match(res.headers.get('content-disposition'), new RegExp(`${s.id}\\.mcap`));
  const bytes = new Uint8Array(await res.arrayBuffer());
  await checkMcap(bytes, s.id, samples, commands);

  // The CLI writes the same file from the archive.
  const out = path.join(dataDir, 'run.mcap');
  const cli = spawnSync(AMSIM, ['runs', 'export', s.id, '--format', 'mcap', '-o', out, '--data-dir', dataDir], { encoding: 'utf8' });
  assert.equal(cli.status, 0, cli.stderr);
  await checkMcap(new Uint8Array(fs.readFileSync(out)), s.id, samples, commands);

  assert.equal((await api(server, 'GET', `/api/sessions/${s.id}/export?format=xml`)).status, 400);
});

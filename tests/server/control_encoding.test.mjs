// The controller socket's encodings and field selection: a lockstep run driven over the
// binary encoding (all fields or a few) gives the JSON run's samples bit for bit, each
// request's doubles are the JSON request's own, exactly the fields asked for arrive, unknown
// names are refused at connect, and bad binary commands get the JSON path's errors while the
// session goes on. No test here depends on timing: every wait is for a condition.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import WebSocket from 'ws';
import { startServer, api, createSession, waitFor, waitForState, openSocket } from './harness.mjs';

let server;
before(async () => { server = await startServer(['--no-archive']); });
after(async () => { await server.stop(); });

const REQUEST_FIELDS = ['t', 'Ts', 'xi', 'xi_dot', 'xi_ref', 'xi_ref_dot', 'xi_ref_ddot', 'e', 'e_dot', 'M0', 'C0_xidot', 'G0'];
const SIZE = { t: 1, Ts: 1, M0: 64 };
const sizeOf = (name) => SIZE[name] ?? 8;
const maskOf = (names) => names.reduce((m, n) => m | (1 << REQUEST_FIELDS.indexOf(n)), 0);

// A binary request as {magic, version, count, mask, link, seq, fields: {name: [doubles]}},
// read with a DataView (a ws Buffer is a view into a pool: any alignment).
function decodeRequest(buf) {
  const view = new DataView(buf.buffer, buf.byteOffset, buf.byteLength);
  const r = {
    magic: buf.toString('latin1', 0, 4), version: view.getUint16(4, true), count: view.getUint16(6, true),
    mask: view.getUint32(8, true), link: view.getUint32(12, true), seq: view.getBigUint64(16, true), fields: {},
  };
  let at = 24;
  REQUEST_FIELDS.forEach((name, bit) => {
    if (!(r.mask & (1 << bit))) return;
    r.fields[name] = Array.from({ length: sizeOf(name) }, (_, i) => view.getFloat64(at + 8 * i, true));
    at += 8 * sizeOf(name);
  });
  assert.equal(at, buf.byteLength, 'the frame holds exactly its mask\'s fields');
  return r;
}

// The binary command; `patch(view)` may spoil it.
function encodeCommand(link, seq, u, patch = () => {}) {
  const view = new DataView(new ArrayBuffer(24 + 8 * u.length));
  [0x41, 0x4d, 0x43, 0x4d].forEach((c, i) => view.setUint8(i, c));  // "AMCM"
  view.setUint16(4, 1, true);
  view.setUint16(6, u.length, true);
  view.setUint32(8, 1, true);
  view.setUint32(12, link, true);
  view.setBigUint64(16, BigInt(seq), true);
  u.forEach((x, i) => view.setFloat64(24 + 8 * i, x, true));
  patch(view);
  return Buffer.from(view.buffer);
}

// A JSON request's fields flattened as the binary frame holds them (M0 row-major).
const flat = (value) => (Array.isArray(value) ? value.flat() : [value]);

// Computed-torque PD from the request's own terms, the same arithmetic for either encoding.
const KP = 400, KD = 40;
function law(f) {
  const M0 = flat(f.M0);
  const a = Array.from({ length: 8 }, (_, i) => f.xi_ref_ddot[i] - KD * f.e_dot[i] - KP * f.e[i]);
  return Array.from({ length: 8 }, (_, i) => {
    let sum = 0;
    for (let j = 0; j < 8; ++j) sum += M0[8 * i + j] * a[j];
    return sum + f.C0_xidot[i] + f.G0[i];
  });
}
const LAW_FIELDS = ['xi_ref_ddot', 'e', 'e_dot', 'M0', 'C0_xidot', 'G0'];

const scenario = { preset: 'paper', duration: 0.3, dt: 0.001, controller: { type: 'external', observer: { enabled: false } } };
const INSTANTS = 301;

// Drives session `id` over the controller socket with `query` to its end, answering each
// request with `law`; resolves to the requests' fields by seq.
async function drive(id, query = '') {
  const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/sessions/${id}/control${query}`);
  const requests = new Map();
  const ended = new Promise((resolve, reject) => {
    ws.on('message', (data, isBinary) => {
      if (isBinary) {
        const r = decodeRequest(data);
        requests.set(Number(r.seq), r.fields);
        ws.send(encodeCommand(r.link, r.seq, law(r.fields)));
        return;
      }
      const m = JSON.parse(data.toString());
      if (m.type === 'control_request') {
        const { type, session, seq, ...fields } = m;
        requests.set(seq, fields);
        ws.send(JSON.stringify({ op: 'control', seq, u: law(fields) }));
      } else if (m.type === 'state' && m.state !== 'running' && m.state !== 'paused') {
        resolve(m.state);
      } else if (m.type === 'error' || m.type === 'control_ignored') {
        reject(new Error(`unexpected ${JSON.stringify(m)}`));
      }
    });
    ws.on('error', reject);
  });
  const state = await ended;
  ws.close();
  assert.equal(state, 'finished');
  return requests;
}

const compared = ['t', 'xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f'];
async function samplesOf(id) { return (await api(server, 'GET', `/api/sessions/${id}/samples`)).body; }

test('a lockstep run over the binary encoding equals the JSON run bit for bit, with all fields or a few', async () => {
  const runs = {};
  for (const [name, query] of [
    ['json', ''], ['binary', '?encoding=binary'],
    ['binary_fields', `?encoding=binary&fields=${LAW_FIELDS.join(',')}`], ['json_fields', `?fields=${LAW_FIELDS.join(',')}`],
  ]) {
    const s = await createSession(server, { scenario, mode: 'fast' });
    const requests = await drive(s.id, query);
    const done = await waitForState(server, s.id, 'finished');
    runs[name] = { id: s.id, requests, done, samples: await samplesOf(s.id) };
  }
  const ref = runs.json;
  assert.equal(ref.requests.size, INSTANTS);
  for (const [name, run] of Object.entries(runs)) {
    assert.equal(run.done.steps, ref.done.steps, name);
    assert.deepEqual(run.done.metrics, ref.done.metrics, `${name}: metrics identical`);
    for (const key of compared) assert.deepEqual(run.samples[key], ref.samples[key], `${name}: samples.${key} identical`);
    assert.equal(run.done.controller_link.commands, INSTANTS, name);
    assert.equal(run.done.controller_link.rejected + run.done.controller_link.ignored, 0, name);
    // Each request's doubles are the JSON request's, bit for bit (Object.is tells -0 from 0).
    assert.equal(run.requests.size, INSTANTS, name);
    for (const [seq, fields] of run.requests) {
      const expected = ref.requests.get(seq);
      assert.deepEqual(Object.keys(fields).sort(), (name.endsWith('fields') ? LAW_FIELDS : REQUEST_FIELDS).slice().sort(),
        `${name}: the fields asked for`);
      for (const [field, value] of Object.entries(fields)) {
        const a = flat(value), b = flat(expected[field]);
        assert.equal(a.length, b.length);
        for (let i = 0; i < a.length; ++i)
          if (!Object.is(a[i], b[i])) assert.fail(`${name}: seq ${seq} ${field}[${i}] is ${a[i]}, JSON says ${b[i]}`);
      }
    }
  }
});

test('field selection delivers exactly the fields asked for, in JSON and binary', async () => {
  const s = await createSession(server, { scenario: { ...scenario, controller: { ...scenario.controller, external: { timeout: 10 } } }, mode: 'fast' });
  const json = await openSocket(server, `/api/sessions/${s.id}/control?fields=xi,e,M0`);
  const req = await json.next((m) => m.type === 'control_request');
  assert.deepEqual(Object.keys(req).filter((k) => k !== '_received').sort(), ['M0', 'e', 'seq', 'session', 'type', 'xi']);
  assert.equal(req.M0.length, 8);
  await json.close();
  await waitFor(async () => !(await api(server, 'GET', `/api/sessions/${s.id}`)).body.controller_link.connected,
    10000, 'the first controller to be detached');

  // Reconnecting with another format: the pending request comes again, now as asked.
  const bin = await openSocket(server, `/api/sessions/${s.id}/control?encoding=binary&fields=t,xi,e,M0`);
  const frame = (await bin.next((m) => m.type === 'binary')).data;
  assert.equal(frame.length, 24 + 8 * (1 + 8 + 8 + 64));
  const r = decodeRequest(frame);
  assert.equal(r.magic, 'AMRQ');
  assert.equal(r.version, 1);
  assert.equal(r.count, 81);
  assert.equal(r.mask, maskOf(['t', 'xi', 'e', 'M0']));
  assert.equal(r.link, 0);
  assert.equal(r.seq, 0n);
  assert.deepEqual(Object.keys(r.fields), ['t', 'xi', 'e', 'M0']);
  assert.deepEqual(r.fields.xi, req.xi);
  assert.deepEqual(r.fields.M0, req.M0.flat());
  bin.ws.send(encodeCommand(r.link, r.seq, Array(8).fill(0)));
  const second = decodeRequest((await bin.next((m) => m.type === 'binary')).data);
  assert.equal(second.seq, 1n);
  await bin.close();
  await api(server, 'POST', `/api/sessions/${s.id}/stop`);
});

// An upgrade the server refuses: its status and JSON body.
function refusedUpgrade(path) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(`ws://127.0.0.1:${server.port}${path}`);
    ws.on('unexpected-response', (req, res) => {
      let body = '';
      res.on('data', (d) => { body += d; });
      res.on('end', () => { resolve({ status: res.statusCode, body: JSON.parse(body) }); req.destroy(); });
    });
    ws.on('open', () => { ws.close(); reject(new Error(`${path} was accepted`)); });
    ws.on('error', (e) => { if (!String(e.message).includes('Unexpected server response')) reject(e); });
  });
}

test('unknown field names and encodings are refused at connect, naming them', async () => {
  const s = await createSession(server, { scenario, mode: 'fast' });
  const unknown = await refusedUpgrade(`/api/sessions/${s.id}/control?encoding=binary&fields=xi,xi_dott,M0`);
  assert.equal(unknown.status, 400);
  assert.equal(unknown.body.error.code, 'unknown_field');
  assert.equal(unknown.body.error.path, 'fields');
  assert.match(unknown.body.error.message, /'xi_dott'/);
  const encoding = await refusedUpgrade(`/api/sessions/${s.id}/control?encoding=msgpack`);
  assert.equal(encoding.status, 400);
  assert.equal(encoding.body.error.code, 'invalid_value');
  assert.equal(encoding.body.error.path, 'encoding');
  const empty = await refusedUpgrade(`/api/sessions/${s.id}/control?fields=`);
  assert.equal(empty.body.error.path, 'fields');

  const sock = await openSocket(server, '/api/ws');
  const refused = await sock.request('control_attach', { session: s.id, fields: ['xi', 'bogus'] });
  assert.equal(refused.type, 'error');
  assert.equal(refused.error.code, 'unknown_field');
  assert.equal(refused.error.path, 'fields.1');
  assert.match(refused.error.message, /'bogus'/);
  const badEncoding = await sock.request('control_attach', { session: s.id, encoding: 'xml' });
  assert.equal(badEncoding.error.path, 'encoding');
  await sock.close();
  const d = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(d.controller_link.connects, 0, 'no refused controller was attached');
  await api(server, 'POST', `/api/sessions/${s.id}/stop`);
});

test('bad binary commands get clear errors, lose nothing accepted, and the session goes on', async () => {
  const s = await createSession(server, { scenario: { ...scenario, controller: { ...scenario.controller, external: { timeout: 10 } } }, mode: 'fast' });
  const sock = await openSocket(server, `/api/sessions/${s.id}/control?encoding=binary`);
  const r0 = decodeRequest((await sock.next((m) => m.type === 'binary')).data);
  const zero = Array(8).fill(0);
  const good = encodeCommand(r0.link, r0.seq, zero);
  const errorFor = async (frame) => {
    sock.ws.send(frame);
    return sock.next((m) => m.type === 'error' || m.type === 'control_ignored');
  };
  const cases = [
    ['short', good.subarray(0, 20), 400, 'invalid_length', ''],
    ['long', Buffer.concat([good, Buffer.alloc(8)]), 400, 'invalid_length', ''],
    ['bad magic', encodeCommand(0, 0, zero, (v) => v.setUint8(3, 0x51)), 400, 'invalid_value', 'magic'],
    ['bad version', encodeCommand(0, 0, zero, (v) => v.setUint16(4, 2, true)), 400, 'unsupported_version', 'version'],
    ['bad mask', encodeCommand(0, 0, zero, (v) => v.setUint32(8, 0, true)), 400, 'invalid_value', 'mask'],
    ['7 numbers', encodeCommand(0, 0, zero.slice(1)), 400, 'invalid_length', 'u'],
    ['NaN in u', encodeCommand(0, 0, [0, 0, 0, NaN, 0, 0, 0, 0]), 400, 'out_of_range', 'u.3'],
    ['infinite u', encodeCommand(0, 0, [0, 0, 0, 0, 0, 0, 0, -Infinity]), 400, 'out_of_range', 'u.7'],
    ['wrong link', encodeCommand(5, 0, zero), 409, 'not_attached', 'link'],
  ];
  for (const [what, frame, status, code, path] of cases) {
    const e = await errorFor(frame);
    assert.equal(e.type, 'error', what);
    assert.equal(e.status, status, what);
    assert.equal(e.error.code, code, what);
    assert.equal(e.error.path, path, what);
    assert.ok(e.error.message.length > 10, `${what}: ${e.error.message}`);
  }
  const ignored = await errorFor(encodeCommand(0, 7, zero));
  assert.equal(ignored.type, 'control_ignored');
  assert.equal(ignored.seq, 7);
  assert.equal(ignored.awaited, 0);
  let d = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  assert.equal(d.steps, 0, 'nothing applied');
  assert.equal(d.controller_link.rejected, 3, 'bad u values count as rejected, as in JSON');
  assert.equal(d.controller_link.ignored, 1);
  assert.equal(d.state, 'running');

  // The good command, then at once a bad frame and a NaN for the same seq: what was
  // accepted stays accepted, and the next request comes.
  sock.ws.send(good);
  sock.ws.send(good.subarray(0, 30));
  sock.ws.send(encodeCommand(0, 0, [NaN, 0, 0, 0, 0, 0, 0, 0]));
  const r1 = decodeRequest((await sock.next((m) => m.type === 'binary')).data);
  assert.equal(r1.seq, 1n);
  assert.equal((await sock.next((m) => m.type === 'error')).error.code, 'invalid_length');
  assert.equal((await sock.next((m) => m.type === 'error')).error.path, 'u.0');

  // And it runs to its end.
  const answer = (m) => { if (m.type === 'binary') { const r = decodeRequest(m.data); sock.ws.send(encodeCommand(r.link, r.seq, zero)); } };
  for (const m of sock.messages.splice(0)) answer(m);
  sock.ws.send(encodeCommand(r1.link, r1.seq, zero));
  sock.ws.on('message', (data, isBinary) => answer(isBinary ? { type: 'binary', data } : {}));
  d = await waitForState(server, s.id, 'finished');
  assert.equal(d.controller_link.commands, INSTANTS);
  assert.equal(d.controller_link.applied, INSTANTS);
  await sock.close();
  assert.equal((await api(server, 'GET', '/api/health')).status, 200);
});

test('/api/ws: control_attach with encoding and fields, binary commands by link', async () => {
  const a = await createSession(server, { scenario, mode: 'fast' });
  const b = await createSession(server, { scenario, mode: 'fast' });
  const sock = await openSocket(server, '/api/ws');
  const attachedA = await sock.request('control_attach', { session: a.id, encoding: 'binary', fields: LAW_FIELDS });
  assert.deepEqual(attachedA.result, { session: a.id, attached: true, encoding: 'binary', fields: LAW_FIELDS, link: 1 });
  const attachedB = await sock.request('control_attach', { session: b.id, encoding: 'binary' });
  assert.equal(attachedB.result.link, 2);
  assert.equal(attachedB.result.fields.length, REQUEST_FIELDS.length);

  const bad = encodeCommand(9, 0, Array(8).fill(0));
  sock.ws.send(bad);
  const refused = await sock.next((m) => m.type === 'error');
  assert.equal(refused.status, 409);
  assert.equal(refused.error.code, 'not_attached');
  assert.equal(refused.error.path, 'link');

  // Both sessions' requests on the one socket, told apart by their link.
  const seen = { 1: 0, 2: 0 };
  const answer = (m) => {
    if (m.type !== 'binary') return;
    const r = decodeRequest(m.data);
    ++seen[r.link];
    sock.ws.send(encodeCommand(r.link, r.seq, law(r.fields)));
  };
  for (const m of sock.messages.splice(0)) answer(m);
  sock.ws.on('message', (data, isBinary) => { if (isBinary) answer({ type: 'binary', data }); });
  const [da, db] = [await waitForState(server, a.id, 'finished'), await waitForState(server, b.id, 'finished')];
  assert.equal(seen[1], INSTANTS);
  assert.equal(seen[2], INSTANTS);
  assert.deepEqual(da.metrics, db.metrics, 'the same law on the same scenario: the same run, whichever fields');
  await sock.close();
});

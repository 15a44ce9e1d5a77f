// The bad-request table: each request gets the right 4xx with {"error": {code, message,
// path}} naming the problem, and the server stays healthy after all of them.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { AMSIM, startServer, api, createSession, rawRequest, openSocket } from './harness.mjs';

let server;
let live;
before(async () => {
  server = await startServer(['--max-sessions', '3', '--max-body', '4096', '--max-message', '4096', '--max-duration', '60']);
  live = await createSession(server, { scenario: { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: 50 } });
});
after(async () => { await server.stop(); });

const ok = { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: 1 };

const table = (g = Object.keys(live.gains).find((k) => typeof live.gains[k] === 'number')) => [
  // [name, method, path, body, status, code (or null for any), path field (substring) or null]
  ['malformed JSON', 'POST', '/api/sessions', '{"scenario": {', 400, 'invalid_json', null],
  ['empty body', 'POST', '/api/sessions', '', 400, 'invalid_json', null],
  ['number too large for a double', 'POST', '/api/sessions', '{"scenario": {"dt": 1e999}}', 400, 'invalid_json', null],
  ['huge array index in a patch', 'POST', '/api/sessions',
    '{"scenario": {"disturbance": {"99999999999999999999999": {}}}}', 400, 'unknown_field', 'disturbance.99999999999999999999999'],
  ['body not an object', 'POST', '/api/sessions', '[1,2]', 400, 'invalid_type', null],
  ['missing scenario', 'POST', '/api/sessions', { mode: 'fast' }, 400, 'missing_field', 'scenario'],
  ['typo in a run option', 'POST', '/api/sessions', { scenario: ok, mdoe: 'fast' }, 400, 'unknown_field', 'mdoe'],
  ['typo in the scenario', 'POST', '/api/sessions', { scenario: { ...ok, duraton: 2 } }, 400, null, 'duraton'],
  ['wrong type of mode', 'POST', '/api/sessions', { scenario: ok, mode: 3 }, 400, 'invalid_type', 'mode'],
  ['unknown mode', 'POST', '/api/sessions', { scenario: ok, mode: 'slow' }, 400, 'invalid_value', 'mode'],
  ['negative rate', 'POST', '/api/sessions', { scenario: ok, rate: -1 }, 400, 'out_of_range', 'rate'],
  ['rate as string', 'POST', '/api/sessions', { scenario: ok, rate: 'fast' }, 400, 'invalid_type', 'rate'],
  ['zero stream rate', 'POST', '/api/sessions', { scenario: ok, stream_hz: 0 }, 400, 'out_of_range', 'stream_hz'],
  ['huge number (non-finite)', 'POST', '/api/sessions', '{"scenario": {"preset": "paper", "dt": 1e999}}', 400, null, null],
  ['negative dt', 'POST', '/api/sessions', { scenario: { ...ok, dt: -0.001 } }, 400, null, 'dt'],
  ['unknown preset', 'POST', '/api/sessions', { scenario: { preset: 'papr' } }, 400, null, 'preset'],
  ['unknown controller', 'POST', '/api/sessions', { scenario: { ...ok, controller: { type: 'pid' } } }, 400, null, 'controller'],
  ['duration over the server limit', 'POST', '/api/sessions', { scenario: { ...ok, duration: 1000 } }, 400, 'out_of_range', 'duration'],
  ['open-ended when limited', 'POST', '/api/sessions', { scenario: { ...ok, duration: null } }, 400, 'out_of_range', 'duration'],
  ['step count does not fit', 'POST', '/api/sessions', { scenario: { ...ok, duration: 1e308 } }, 400, 'out_of_range', 'scenario.duration'],
  ['oversized body', 'POST', '/api/sessions', JSON.stringify({ scenario: ok, pad: 'x'.repeat(10000) }), 413, 'body_too_large', null],
  ['deeply nested JSON', 'POST', '/api/sessions', '['.repeat(200) + ']'.repeat(200), 400, 'invalid_json', null],
  ['unknown session', 'GET', '/api/sessions/nope', undefined, 404, 'unknown_session', 'id'],
  ['unknown session pause', 'POST', '/api/sessions/nope/pause', undefined, 404, 'unknown_session', null],
  ['unknown endpoint', 'GET', '/api/nothing', undefined, 404, 'not_found', null],
  ['unknown session action', 'POST', `/api/sessions/${live.id}/explode`, undefined, 404, 'not_found', null],
  ['wrong method on sessions', 'PUT', '/api/sessions', '{}', 405, 'method_not_allowed', null],
  ['wrong method on health', 'POST', '/api/health', '{}', 405, 'method_not_allowed', null],
  ['wrong method on pause', 'GET', `/api/sessions/${live.id}/pause`, undefined, 405, 'method_not_allowed', null],
  ['gains not an object', 'PATCH', `/api/sessions/${live.id}/gains`, '[1]', 400, 'invalid_type', 'gains'],
  ['unknown gain', 'PATCH', `/api/sessions/${live.id}/gains`, { kk: 1 }, 400, null, 'kk'],
  ['negative gain', 'PATCH', `/api/sessions/${live.id}/gains`, { [g]: -5 }, 400, null, g],
  ['gain as string', 'PATCH', `/api/sessions/${live.id}/gains`, { [g]: 'big' }, 400, null, g],
  ['bad disturbance term', 'PATCH', `/api/sessions/${live.id}/disturbance`, [{ type: 'tornado' }], 400, null, 'type'],
  ['disturbance wrong shape', 'PATCH', `/api/sessions/${live.id}/disturbance`, { terms: [] }, 400, 'invalid_type', 'disturbance'],
  ['samples: bad every', 'GET', `/api/sessions/${live.id}/samples?every=0`, undefined, 400, 'invalid_query', 'every'],
  ['samples: bad from', 'GET', `/api/sessions/${live.id}/samples?from=abc`, undefined, 400, 'invalid_query', 'from'],
  ['samples: bad format', 'GET', `/api/sessions/${live.id}/samples?format=xml`, undefined, 400, 'invalid_query', 'format'],
  ['samples: unknown parameter', 'GET', `/api/sessions/${live.id}/samples?form=1`, undefined, 400, 'unknown_query', 'form'],
  ['stream without upgrade', 'GET', `/api/sessions/${live.id}/stream`, undefined, 426, 'upgrade_required', null],
];

test('every bad request gets the right 4xx naming the problem', async () => {
  for (const [name, method, path, body, status, code, field] of table()) {
    const r = await api(server, method, path, body);
    assert.equal(r.status, status, `${name}: status ${r.status} ${JSON.stringify(r.body)}`);
    assert.ok(r.body && r.body.error, `${name}: error object`);
    const e = r.body.error;
    assert.equal(typeof e.message, 'string', `${name}: message`);
    assert.ok(e.message.length > 5, `${name}: a real message`);
    assert.equal(typeof e.path, 'string', `${name}: path`);
    if (code) assert.equal(e.code, code, `${name}: code`);
    if (field) assert.ok(e.path.includes(field) || e.message.includes(field), `${name}: names ${field}: ${JSON.stringify(e)}`);
  }
  const health = await api(server, 'GET', '/api/health');
  assert.equal(health.status, 200);
});

test('malformed HTTP gets 400 and the server stays up', async () => {
  const r = await rawRequest(server, 'THIS IS NOT HTTP\r\n\r\n');
  assert.equal(r.status, 400);
  const big = await rawRequest(server, `GET /api/health HTTP/1.1\r\nHost: x\r\nX-Big: ${'a'.repeat(20000)}\r\n\r\n`);
  assert.equal(big.status, 431);
  assert.equal((await api(server, 'GET', '/api/health')).status, 200);
});

test('too many sessions: 429 until one ends, then the oldest ended one makes room', async () => {
  const made = [];
  for (;;) {
    const r = await api(server, 'POST', '/api/sessions', { scenario: { ...ok, duration: 30 } });
    if (r.status === 429) {
      assert.equal(r.body.error.code, 'too_many_sessions');
      break;
    }
    assert.equal(r.status, 201);
    made.push(r.body.id);
    assert.ok(made.length <= 3, 'the limit of 3 holds');
  }
  await api(server, 'POST', `/api/sessions/${made[0]}/stop`);
  const again = await api(server, 'POST', '/api/sessions', { scenario: ok, mode: 'fast' });
  assert.equal(again.status, 201);
  // Evicted from memory, still in the run archive.
  const evicted = await api(server, 'GET', `/api/sessions/${made[0]}`);
  assert.equal(evicted.status, 200);
  assert.equal(evicted.body.archived, true, 'the ended session was evicted from memory');
  assert.equal(evicted.body.state, 'stopped');
  const listed = (await api(server, 'GET', '/api/sessions')).body.sessions.map((x) => x.id);
  assert.ok(listed.includes(made[0]) && listed.includes(again.body.id));
});

test('WebSocket errors carry the same error object; oversized messages close the socket', async () => {
  const sock = await openSocket(server, '/api/ws');
  sock.ws.send('{"op": "get", "id": 7, "session": "nope"}');
  const e1 = await sock.next((m) => m.id === 7);
  assert.equal(e1.type, 'error');
  assert.equal(e1.error.code, 'unknown_session');
  sock.ws.send('not json');
  const e2 = await sock.next((m) => m.type === 'error' && m.id === null);
  assert.equal(e2.error.code, 'invalid_json');
  sock.ws.send('{"op": "start", "id": "a", "scenario": {"preset": "paper", "dt": -1}}');
  const e3 = await sock.next((m) => m.id === 'a');
  assert.equal(e3.type, 'error');
  assert.match(e3.error.path, /dt/);
  sock.ws.send('{"op": "fly", "id": 9}');
  assert.equal((await sock.next((m) => m.id === 9)).error.code, 'unknown_op');
  sock.ws.send('{"op": "list"}');
  assert.equal((await sock.next((m) => m.type === 'error' && m.error.path === 'id')).error.code, 'missing_field');
  const closed = new Promise((r) => sock.ws.once('close', (code) => r(code)));
  sock.ws.send(JSON.stringify({ op: 'list', id: 1, pad: 'x'.repeat(10000) }));
  assert.equal(await closed, 1009, 'message too big');
  assert.equal((await api(server, 'GET', '/api/health')).status, 200);
});

test('invalid UTF-8 in names the server echoes back gets a 4xx, not a crash', async () => {
  const bytes = Buffer.concat([Buffer.from('{"scenario": {"preset": "paper"}, "'), Buffer.from([0xb6, 0xff]), Buffer.from('": 1}')]);
  const r = await fetch(server.base + '/api/sessions', { method: 'POST', body: bytes });
  assert.equal(r.status, 400);
  const sock = await openSocket(server, '/api/ws');
  sock.ws.send(Buffer.concat([Buffer.from('{"id": 5, "op": "'), Buffer.from([0xb6, 0xb6]), Buffer.from('"}')]), { binary: true });
  const reply = await sock.next((m) => m.id === 5 || m.id === null);
  assert.equal(reply.type, 'error');
  await sock.close();
  assert.equal((await api(server, 'GET', '/api/health')).status, 200);
});

test('every 405 names the allowed methods in Allow, the same list as its message', async () => {
  const cases = [
    // [method, path, the methods the endpoint has]
    ['PUT', '/api/sessions', 'GET, POST'],
    ['POST', '/api/health', 'GET'],
    ['DELETE', '/api/presets', 'GET'],
    ['POST', '/api/ws', 'GET'],
    ['GET', `/api/sessions/${live.id}/pause`, 'POST'],
    ['POST', `/api/sessions/${live.id}`, 'GET, DELETE'],
    ['GET', `/api/sessions/${live.id}/gains`, 'PATCH'],
    ['GET', `/api/sessions/${live.id}/disturbance`, 'PATCH, PUT'],
    ['POST', `/api/sessions/${live.id}/samples`, 'GET'],
    ['GET', `/api/sessions/${live.id}/replay`, 'POST'],
    ['POST', '/metrics', 'GET, HEAD'],
    ['POST', '/index.html', 'GET, HEAD'],
  ];
  for (const [method, path, allow] of cases) {
    const r = await api(server, method, path, method === 'GET' ? undefined : '{}');
    assert.equal(r.status, 405, `${method} ${path}: ${JSON.stringify(r.body)}`);
    assert.equal(r.headers.get('allow'), allow, `${method} ${path}: Allow header`);
    assert.equal(r.body.error.code, 'method_not_allowed');
    assert.ok(r.body.error.message.endsWith(`(allowed: ${allow})`), `${method} ${path}: ${r.body.error.message}`);
  }
});

test('the server names the version CMake builds it as, in Server and /api/health', async () => {
  const r = await api(server, 'GET', '/api/health');
  const { execFileSync } = await import('node:child_process');
  const printed = execFileSync(AMSIM, ['--version']).toString().trim();
  assert.match(r.body.version, /^\d+\.\d+\.\d+$/);
  assert.equal(printed, `amsim ${r.body.version}`);
  assert.equal(r.headers.get('server'), `amsim/${r.body.version}`);
});

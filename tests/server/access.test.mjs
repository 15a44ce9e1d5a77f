// --token and Origin checks: every API and WebSocket request must carry the token (bearer
// header or ?token=); WebSocket upgrades and API calls from a foreign Origin are refused.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, api, openSocket, upgradeStatus, createSession } from './harness.mjs';

const TOKEN = 's3cret-token';
let server;
before(async () => { server = await startServer(['--token', TOKEN]); });
after(async () => { await server.stop(); });

const bearer = { authorization: `Bearer ${TOKEN}` };
const scenario = { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: 5 };

test('HTTP API requires the token', async () => {
  const none = await api(server, 'GET', '/api/sessions');
  assert.equal(none.status, 401);
  assert.equal(none.body.error.code, 'unauthorized');
  const wrong = await api(server, 'GET', '/api/sessions', undefined, { authorization: 'Bearer nope' });
  assert.equal(wrong.status, 401);
  const post = await api(server, 'POST', '/api/sessions', { scenario });
  assert.equal(post.status, 401, 'no session is created without the token');
  assert.equal((await api(server, 'GET', '/api/sessions', undefined, bearer)).status, 200);
  assert.equal((await api(server, 'GET', `/api/health?token=${TOKEN}`)).status, 200);
});

test('WebSocket upgrades require the token and a matching Origin', async () => {
  const r = await api(server, 'POST', '/api/sessions', { scenario }, bearer);
  assert.equal(r.status, 201);
  const id = r.body.id;
  assert.equal(await upgradeStatus(server, '/api/ws'), 401);
  assert.equal(await upgradeStatus(server, `/api/sessions/${id}/stream`), 401);
  assert.equal(await upgradeStatus(server, '/api/ws?token=wrong'), 401);
  assert.equal(await upgradeStatus(server, `/api/ws?token=${TOKEN}`, { origin: 'http://evil.example' }), 403);
  assert.equal(await upgradeStatus(server, `/api/sessions/${id}/stream?token=${TOKEN}`, { origin: 'http://evil.example' }), 403);
  assert.equal(await upgradeStatus(server, `/api/ws`, { headers: bearer }), 101);
  // Same origin as the server (what the dashboard sends) is fine.
  const sock = await openSocket(server, `/api/sessions/${id}/stream?token=${TOKEN}`, { origin: `http://127.0.0.1:${server.port}` });
  await sock.next((m) => m.type === 'state');
  await sock.close();
});

test('a foreign Origin cannot drive the HTTP API either', async () => {
  const r = await api(server, 'POST', '/api/sessions', { scenario }, { ...bearer, origin: 'http://evil.example' });
  assert.equal(r.status, 403);
  assert.equal(r.body.error.code, 'forbidden_origin');
});

test('without --token the API is open but foreign Origins are still refused', async () => {
  const open = await startServer();
  try {
    const s = await createSession(open, { scenario });
    assert.equal(await upgradeStatus(open, `/api/sessions/${s.id}/stream`), 101);
    assert.equal(await upgradeStatus(open, `/api/sessions/${s.id}/stream`, { origin: 'http://evil.example' }), 403);
  } finally {
    await open.stop();
  }
});

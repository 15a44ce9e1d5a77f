// SIGINT and SIGTERM stop the server cleanly: running sessions stop (subscribers get the
// final event), WebSockets are closed with "going away", and the exit code is 0.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, createSession, openSocket } from './harness.mjs';

for (const signal of ['SIGTERM', 'SIGINT']) {
  test(`clean shutdown on ${signal}`, async () => {
    const server = await startServer();
    const s = await createSession(server, { scenario: { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: null } });
    const stream = await openSocket(server, `/api/sessions/${s.id}/stream?hz=100`);
    const control = await openSocket(server, '/api/ws');
    await control.request('subscribe', { session: s.id });
    await stream.next((m) => m.type === 'sample');
    const closes = [stream, control].map((c) => new Promise((r) => c.ws.once('close', (code) => r(code))));
    const code = await server.stop(signal);
    assert.equal(code, 0, `exit code; stderr: ${server.stderr}`);
    const final = stream.messages.find((m) => m.type === 'state' && m.state === 'stopped');
    assert.ok(final, 'the stream saw the session stop');
    for (const c of await Promise.all(closes)) assert.ok(c === 1001 || c === 1006, `close code ${c}`);
    assert.match(server.stderr, /stopped/);
  });
}

// Starts a real `amsim serve` on an ephemeral 127.0.0.1 port and gives tests small
// clients for it: fetch-based JSON calls and `ws` WebSocket helpers with bounded waits.
import { once } from 'node:events';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import WebSocket from 'ws';
import { startServe } from '../support/server_process.mjs';

export const AMSIM = process.env.AMSIM_BIN || new URL('../../build/amsim', import.meta.url).pathname;

// A fresh data directory (run archive) for a test's server; removed by the caller when
// it passes one itself, by stop() when the harness made it.
export function tempDataDir() {
  return fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-test-data-'));
}

export async function startServer(extraArgs = []) {
  const s = await startServe({
    amsim: AMSIM, args: ['--no-dds', '--workers', '2', ...extraArgs], tempPrefix: 'amsim-test-data-', startTimeoutMs: 10000,
  });
  return {
    proc: s.proc, port: s.port, base: s.base,
    get stderr() { return s.stderr(); },
    get stdout() { return s.stdout(); },
    // Stops with SIGTERM (or `signal`) and resolves to the exit code (null if it had to be
    // killed).
    stop: (signal = 'SIGTERM') => s.stop({ signal }),
  };
}

// JSON request; resolves to {status, body, headers}. `body` may be an object (sent as
// JSON) or a string (sent as is).
export async function api(server, method, path, body, headers = {}) {
  const init = { method, headers: { ...headers } };
  if (body !== undefined) {
    init.body = typeof body === 'string' ? body : JSON.stringify(body);
    init.headers['content-type'] = 'application/json';
  }
  const res = await fetch(server.base + path, init);
  const text = await res.text();
  let parsed = text;
  if ((res.headers.get('content-type') || '').startsWith('application/json')) parsed = JSON.parse(text);
  return { status: res.status, body: parsed, headers: res.headers };
}

export async function createSession(server, spec) {
  const r = await api(server, 'POST', '/api/sessions', spec);
  if (r.status !== 201) throw new Error(`create failed: ${r.status} ${JSON.stringify(r.body)}`);
  return r.body;
}

export async function waitFor(predicate, timeoutMs = 10000, what = 'condition') {
  const start = Date.now();
  for (;;) {
    const v = await predicate();
    if (v) return v;
    if (Date.now() - start > timeoutMs) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 20));
  }
}

export async function waitForState(server, id, states, timeoutMs = 10000) {
  const wanted = Array.isArray(states) ? states : [states];
  return waitFor(async () => {
    const r = await api(server, 'GET', `/api/sessions/${id}`);
    return wanted.includes(r.body.state) ? r.body : null;
  }, timeoutMs, `session ${id} to be ${wanted.join('|')}`);
}

// A WebSocket that records every parsed message; `next(pred)` waits for a matching one. A
// binary message is recorded as {type: 'binary', data: Buffer}.
export async function openSocket(server, path, options = {}) {
  const ws = new WebSocket(`ws://127.0.0.1:${server.port}${path}`, options);
  const messages = [];
  const waiters = [];
  ws.on('message', (data, isBinary) => {
    const msg = isBinary ? { type: 'binary', data } : JSON.parse(data.toString());
    msg._received = performance.now();
    messages.push(msg);
    for (const w of [...waiters]) {
      if (w.pred(msg)) { waiters.splice(waiters.indexOf(w), 1); clearTimeout(w.timer); w.resolve(msg); }
    }
  });
  await new Promise((resolve, reject) => {
    ws.once('open', resolve);
    ws.once('error', reject);
    ws.once('unexpected-response', (req, res) => reject(Object.assign(new Error(`upgrade refused: ${res.statusCode}`), { statusCode: res.statusCode })));
  });
  let nextId = 1;
  const sock = {
    ws, messages,
    next(pred, timeoutMs = 10000) {
      const found = messages.find(pred);
      if (found) { messages.splice(messages.indexOf(found), 1); return Promise.resolve(found); }
      return new Promise((resolve, reject) => {
        const w = { pred, resolve: (m) => { messages.splice(messages.indexOf(m), 1); resolve(m); } };
        w.timer = setTimeout(() => { waiters.splice(waiters.indexOf(w), 1); reject(new Error('timed out waiting for a message')); }, timeoutMs);
        waiters.push(w);
      });
    },
    // /api/ws request: sends {op, id, ...} and resolves to the reply or error with that id.
    request(op, fields = {}) {
      const id = nextId++;
      ws.send(JSON.stringify({ op, id, ...fields }));
      return sock.next((m) => (m.type === 'reply' || m.type === 'error') && m.id === id);
    },
    // Resolves once the socket is closed, also when the server closed it already (a client
    // cut off as stalled): waiting for a 'close' event that has fired would never end.
    close() {
      if (ws.readyState === WebSocket.CLOSED) return Promise.resolve();
      const closed = once(ws, 'close');
      ws.close();
      return closed;
    },
  };
  return sock;
}

// Refused upgrades: resolves to the HTTP status the server answered with.
export function upgradeStatus(server, path, options = {}) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(`ws://127.0.0.1:${server.port}${path}`, options);
    ws.on('unexpected-response', (req, res) => { resolve(res.statusCode); req.destroy(); });
    ws.on('open', () => { ws.close(); resolve(101); });
    ws.on('error', (e) => { if (!String(e.message).includes('Unexpected server response')) reject(e); });
  });
}

export const paperShort = (overrides = {}) => ({ preset: 'paper', duration: 1.0, dt: 0.001, ...overrides });

// A raw HTTP/1.1 exchange over a TCP socket (for targets fetch would normalize, bodies
// fetch would refuse to send, and malformed requests). Resolves to {status, text}.
import net from 'node:net';
export function rawRequest(server, requestText, timeoutMs = 5000) {
  return new Promise((resolve, reject) => {
    const sock = net.connect(server.port, '127.0.0.1');
    let data = '';
    const timer = setTimeout(() => { sock.destroy(); reject(new Error('raw request timed out')); }, timeoutMs);
    sock.on('connect', () => sock.write(requestText));
    sock.on('data', (d) => {
      data += d;
      const m = data.match(/^HTTP\/1\.1 (\d+)/);
      const end = data.indexOf('\r\n\r\n');
      if (m && end >= 0) {
        const len = Number((data.match(/content-length: *(\d+)/i) || [])[1] || 0);
        if (data.length >= end + 4 + len) { clearTimeout(timer); sock.destroy(); resolve({ status: Number(m[1]), text: data.slice(end + 4) }); }
      }
    });
    sock.on('error', (e) => { clearTimeout(timer); reject(e); });
    sock.on('close', () => { clearTimeout(timer); const m = data.match(/^HTTP\/1\.1 (\d+)/); if (m) resolve({ status: Number(m[1]), text: data }); else reject(new Error('closed without a response')); });
  });
}
